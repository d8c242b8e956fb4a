// Per-task checks: rewards at hand-made states and reset ranges. The
// invariants shared by every task are in test_environment.cpp.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "rltsc_sim/environment.h"
#include "rltsc_sim/physics.h"
#include "rltsc_sim/task.h"

namespace rltsc_sim {
namespace {

// A task with direct access to its physics, for setting states by hand.
struct TaskUnderTest {
  explicit TaskUnderTest(const std::string& name)
      : info(find_task(name)), physics(default_mjcf_dir() + "/" + info.mjcf_file), task(info.make(physics)) {}

  void set(const std::string& joint, double position, double velocity = 0.0) {
    const int id = physics.joint_id(joint);
    physics.set_joint_position(id, position);
    physics.data()->qvel[physics.model()->jnt_dofadr[id]] = velocity;
  }
  double reward() {
    mj_forward(physics.model(), physics.data());
    return task->reward(physics);
  }
  void reset(Random& random) {
    physics.reset_data();
    physics.forward_without_actuation();
    task->initialize_episode(physics, random);
    physics.forward_without_actuation();
  }
  double qpos(const std::string& joint) { return physics.joint_position(physics.joint_id(joint)); }

  const TaskInfo& info;
  Physics physics;
  std::unique_ptr<Task> task;
};

TEST(CartpoleSwingup, UprightCentredStillEarnsOne) {
  TaskUnderTest t("cartpole_swingup");
  t.set("slider", 0.0);
  t.set("hinge_1", 0.0);
  EXPECT_NEAR(t.reward(), 1.0, 1e-9);
}

TEST(CartpoleSwingup, HangingEarnsNothing) {
  TaskUnderTest t("cartpole_swingup");
  t.set("hinge_1", M_PI);
  EXPECT_NEAR(t.reward(), 0.0, 1e-9);
}

TEST(CartpoleSwingup, RewardFactorsAtHandMadeState) {
  // Horizontal pole (upright 1/2), cart at x = 2 (one margin: centered =
  // (1 + 0.1)/2), control 0.5 (small_control = (4 + 0.75)/5), angular
  // velocity 5 (one margin: small_velocity = 0.55).
  TaskUnderTest t("cartpole_swingup");
  t.set("slider", 2.0);
  t.set("hinge_1", M_PI / 2, 5.0);
  t.physics.data()->ctrl[0] = 0.5;
  EXPECT_NEAR(t.reward(), 0.5 * 0.55 * 0.95 * 0.55, 1e-9);
}

TEST(CartpoleSwingup, StateObservation) {
  TaskUnderTest t("cartpole_swingup");
  t.set("slider", 0.3, 0.7);
  t.set("hinge_1", 0.4, -1.1);
  t.reward();
  const auto obs = t.task->state_observation(t.physics);
  ASSERT_EQ(obs.size(), 5u);
  EXPECT_NEAR(obs[0], 0.3, 1e-12);
  EXPECT_NEAR(obs[1], std::cos(0.4), 1e-9);
  EXPECT_NEAR(std::abs(obs[2]), std::sin(0.4), 1e-9);
  EXPECT_NEAR(obs[3], 0.7, 1e-12);
  EXPECT_NEAR(obs[4], -1.1, 1e-12);
}

TEST(CartpoleSwingup, ResetHangsPoleNearCentre) {
  TaskUnderTest t("cartpole_swingup");
  Random random(3);
  for (int i = 0; i < 50; ++i) {
    t.reset(random);
    EXPECT_LT(std::abs(t.qpos("slider")), 0.06);  // 0.01 N(0,1): 6 sigma
    EXPECT_LT(std::abs(t.qpos("hinge_1") - M_PI), 0.06);
  }
}

TEST(FingerSpin, RewardIsSpinnerSpeedIndicator) {
  TaskUnderTest t("finger_spin");
  t.set("hinge", 0.0, -20.0);
  EXPECT_EQ(t.reward(), 1.0);
  t.set("hinge", 0.0, -15.0);
  EXPECT_EQ(t.reward(), 1.0);
  t.set("hinge", 0.0, -10.0);
  EXPECT_EQ(t.reward(), 0.0);
  t.set("hinge", 0.0, 20.0);
  EXPECT_EQ(t.reward(), 0.0);
}

TEST(FingerSpin, ResetIsContactFreeAndInRange) {
  TaskUnderTest t("finger_spin");
  Random random(4);
  const double limit = 110.0 * M_PI / 180.0 + 1e-9;
  for (int i = 0; i < 50; ++i) {
    t.reset(random);
    EXPECT_EQ(t.physics.contact_count(), 0);
    EXPECT_LE(std::abs(t.qpos("proximal")), limit);
    EXPECT_LE(std::abs(t.qpos("distal")), limit);
    EXPECT_LE(std::abs(t.qpos("hinge")), M_PI);
  }
  const mjModel* m = t.physics.model();
  EXPECT_DOUBLE_EQ(m->dof_damping[m->jnt_dofadr[t.physics.joint_id("hinge")]], 0.03);
  EXPECT_EQ(m->site_rgba[4 * t.physics.site_id("tip") + 3], 0.0f);
}

TEST(ReacherEasy, RewardWhenFingerWithinTarget) {
  TaskUnderTest t("reacher_easy");
  t.set("shoulder", 0.0);
  t.set("wrist", 0.0);
  // Finger at x = 0.24: target at 0.20 (0.04 away) rewards, at 0.17 (0.07) not.
  double* target = t.physics.data()->mocap_pos;
  target[0] = 0.20;
  target[1] = 0.0;
  EXPECT_EQ(t.reward(), 1.0);
  target[0] = 0.17;
  EXPECT_EQ(t.reward(), 0.0);
}

TEST(ReacherEasy, ResetTargetRadius) {
  TaskUnderTest t("reacher_easy");
  Random random(5);
  for (int i = 0; i < 100; ++i) {
    t.reset(random);
    const double* target = t.physics.data()->mocap_pos;
    const double radius = std::hypot(target[0], target[1]);
    EXPECT_GE(radius, 0.05 - 1e-12);
    EXPECT_LE(radius, 0.20 + 1e-12);
    EXPECT_LE(std::abs(t.qpos("wrist")), 160.0 * M_PI / 180.0 + 1e-9);
  }
}

TEST(CheetahRun, RewardIsForwardSpeedOverTen) {
  TaskUnderTest t("cheetah_run");
  t.set("rootx", 0.0, 5.0);  // every body moves with the root: subtree v = 5
  EXPECT_NEAR(t.reward(), 0.5, 1e-9);
  t.set("rootx", 0.0, 12.0);
  EXPECT_NEAR(t.reward(), 1.0, 1e-12);
  t.set("rootx", 0.0, -3.0);
  EXPECT_EQ(t.reward(), 0.0);
}

TEST(CheetahRun, ResetSettlesAndZeroesTime) {
  TaskUnderTest t("cheetah_run");
  Random random(6);
  t.reset(random);
  EXPECT_EQ(t.physics.data()->time, 0.0);
  EXPECT_GT(t.physics.contact_count(), 0);  // settled onto the ground
  EXPECT_EQ(t.task->state_observation(t.physics).size(), 17u);
  EXPECT_NEAR(t.physics.model()->body_subtreemass[1], 14.0, 1e-9);
}

TEST(CheetahRun, CompiledModelHasTheSuitesNumbers) {
  // The control suite's cheetah.xml, value by value, as MuJoCo compiles it:
  // a typo in a range, gain or length would change the dynamics silently.
  TaskUnderTest t("cheetah_run");
  const mjModel* m = t.physics.model();
  const double deg = M_PI / 180.0;
  EXPECT_EQ(m->opt.timestep, 0.01);
  EXPECT_EQ(m->opt.integrator, mjINT_EULER);
  EXPECT_EQ(m->nq, 9);
  EXPECT_EQ(m->nu, 6);

  struct Leg {
    const char* name;
    double lower_deg, upper_deg, stiffness, damping, gear, body_x, body_z, geom_x, geom_z, geom_deg,
        half_length;
  };
  const Leg legs[] = {{"bthigh", -30, 60, 240, 6, 120, -0.5, 0, 0.1, -0.13, -218, 0.145},
                      {"bshin", -50, 50, 180, 4.5, 90, 0.16, -0.25, -0.14, -0.07, -116, 0.15},
                      {"bfoot", -230, 50, 120, 3, 60, -0.28, -0.14, 0.03, -0.097, -15, 0.094},
                      {"fthigh", -57, 0.4, 180, 4.5, 90, 0.5, 0, -0.07, -0.12, 30, 0.133},
                      {"fshin", -70, 50, 120, 3, 60, -0.14, -0.24, 0.065, -0.09, -34, 0.106},
                      {"ffoot", -28, 28, 60, 1.5, 30, 0.13, -0.18, 0.045, -0.07, -34, 0.07}};
  for (int i = 0; i < 6; ++i) {
    const Leg& leg = legs[i];
    SCOPED_TRACE(leg.name);
    const int joint = t.physics.joint_id(leg.name);
    const int dof = m->jnt_dofadr[joint];
    EXPECT_EQ(m->jnt_type[joint], mjJNT_HINGE);
    EXPECT_EQ(m->jnt_axis[3 * joint + 1], 1.0);
    EXPECT_TRUE(m->jnt_limited[joint]);
    EXPECT_NEAR(m->jnt_range[2 * joint], leg.lower_deg * deg, 1e-12);
    EXPECT_NEAR(m->jnt_range[2 * joint + 1], leg.upper_deg * deg, 1e-12);
    EXPECT_EQ(m->jnt_stiffness[joint], leg.stiffness);
    EXPECT_EQ(m->dof_damping[dof], leg.damping);
    EXPECT_NEAR(m->dof_armature[dof], 0.1, 1e-12);
    // Actuators in the suite's order, one per leg joint.
    EXPECT_EQ(m->actuator_trnid[2 * i], joint);
    EXPECT_EQ(m->actuator_gear[6 * i], leg.gear);
    EXPECT_TRUE(m->actuator_ctrllimited[i]);
    EXPECT_EQ(m->actuator_ctrlrange[2 * i], -1.0);
    EXPECT_EQ(m->actuator_ctrlrange[2 * i + 1], 1.0);

    const int body = t.physics.body_id(leg.name);
    EXPECT_NEAR(m->body_pos[3 * body], leg.body_x, 1e-12);
    EXPECT_NEAR(m->body_pos[3 * body + 2], leg.body_z, 1e-12);
    const int geom = t.physics.geom_id(leg.name);
    EXPECT_EQ(m->geom_type[geom], mjGEOM_CAPSULE);
    EXPECT_NEAR(m->geom_size[3 * geom], 0.046, 1e-12);
    EXPECT_NEAR(m->geom_size[3 * geom + 1], leg.half_length, 1e-12);
    EXPECT_NEAR(m->geom_pos[3 * geom], leg.geom_x, 1e-12);
    EXPECT_NEAR(m->geom_pos[3 * geom + 2], leg.geom_z, 1e-12);
    // A rotation about +y by the suite's angle, up to the quaternion's sign.
    const double* q = m->geom_quat + 4 * geom;
    const double half = 0.5 * leg.geom_deg * deg;
    EXPECT_NEAR(std::abs(q[0] * std::cos(half) + q[2] * std::sin(half)), 1.0, 1e-9);
  }

  for (const char* root : {"rootx", "rootz", "rooty"}) {
    SCOPED_TRACE(root);
    const int joint = t.physics.joint_id(root);
    const int dof = m->jnt_dofadr[joint];
    EXPECT_FALSE(m->jnt_limited[joint]);
    EXPECT_EQ(m->jnt_stiffness[joint], 0.0);
    EXPECT_EQ(m->dof_damping[dof], 0.0);
    EXPECT_EQ(m->dof_armature[dof], 0.0);
  }
  EXPECT_EQ(m->jnt_type[t.physics.joint_id("rooty")], mjJNT_HINGE);
  EXPECT_EQ(m->jnt_axis[3 * t.physics.joint_id("rooty") + 1], 1.0);

  // Body geoms 0.4 0.1 0.1; the ground keeps MuJoCo's default, so a foot's
  // contact takes (1, 0.1, 0.1).
  const int ground = t.physics.geom_id("ground");
  EXPECT_EQ(m->geom_friction[3 * ground], 1.0);
  EXPECT_NEAR(m->geom_friction[3 * ground + 1], 0.005, 1e-12);
  for (int geom = 0; geom < m->ngeom; ++geom) {
    if (geom == ground) continue;
    EXPECT_NEAR(m->geom_friction[3 * geom], 0.4, 1e-12);
    EXPECT_NEAR(m->geom_friction[3 * geom + 1], 0.1, 1e-12);
    EXPECT_EQ(m->geom_condim[geom], 3);
    EXPECT_EQ(m->geom_contype[geom], 1);
    EXPECT_EQ(m->geom_conaffinity[geom], 1);
  }
  EXPECT_NEAR(m->geom_size[3 * t.physics.geom_id("torso") + 1], 0.5, 1e-12);
  EXPECT_NEAR(m->geom_size[3 * t.physics.geom_id("head") + 1], 0.15, 1e-12);
}

TEST(WalkerWalk, StandingStillEarnsOneSixth) {
  // Height 1.3, upright, speed 0: stand = 1, move = 0 -> (0 + 1)/6.
  TaskUnderTest t("walker_walk");
  EXPECT_NEAR(t.reward(), 1.0 / 6.0, 1e-9);
}

TEST(WalkerWalk, StandingAndWalkingEarnsOne) {
  TaskUnderTest t("walker_walk");
  t.set("rootx", 0.0, 1.5);
  EXPECT_NEAR(t.reward(), 1.0, 1e-9);
  t.set("rootx", 0.0, 0.75);  // half a margin short: linear, v 0.5 -> 0.75
  EXPECT_NEAR(t.reward(), (5.0 * 0.75 + 1.0) / 6.0, 1e-9);
}

TEST(WalkerWalk, LyingDownEarnsLittle) {
  TaskUnderTest t("walker_walk");
  t.set("rootz", -1.2);  // torso at 0.1 m
  t.set("rooty", M_PI / 2);
  EXPECT_LT(t.reward(), 0.05);
}

TEST(WalkerWalk, RootyPositiveLeansTorsoTowardPlusX) {
  // The suite's rooty axis is (0, 1, 0): rooty = +0.3 turns the torso's
  // z-axis toward +x by sin 0.3, and the state observation's torso xz entry
  // (the z-axis's x component) reads the same.
  TaskUnderTest t("walker_walk");
  t.set("rooty", 0.3, 2.0);
  mj_forward(t.physics.model(), t.physics.data());
  const int torso = t.physics.body_id("torso");
  const double* xmat = t.physics.data()->xmat + 9 * torso;
  EXPECT_NEAR(xmat[2], std::sin(0.3), 1e-9);
  EXPECT_NEAR(xmat[8], std::cos(0.3), 1e-9);
  const std::vector<double> state = t.task->state_observation(t.physics);
  EXPECT_NEAR(state[1], std::sin(0.3), 1e-9);
  // qvel order rootz, rootx, rooty after the 14 orientations and the height.
  EXPECT_NEAR(state[15 + 2], 2.0, 1e-9);
}

TEST(WalkerWalk, ResetRanges) {
  TaskUnderTest t("walker_walk");
  Random random(7);
  for (int i = 0; i < 30; ++i) {
    t.reset(random);
    EXPECT_EQ(t.qpos("rootx"), 0.0);
    EXPECT_EQ(t.qpos("rootz"), 0.0);
    EXPECT_LE(std::abs(t.qpos("rooty")), M_PI);
    EXPECT_GE(t.qpos("right_knee"), -150.0 * M_PI / 180.0 - 1e-9);
    EXPECT_LE(t.qpos("right_knee"), 1e-9);
  }
  EXPECT_EQ(t.task->state_observation(t.physics).size(), 24u);
}

TEST(BallInCupCatch, RewardWhenBallInCup) {
  TaskUnderTest t("ball_in_cup_catch");
  // Ball body at z 0.2 + q; target centre at 0.6 - 0.05 = 0.55.
  t.set("ball_x", 0.0);
  t.set("ball_z", 0.35);
  EXPECT_EQ(t.reward(), 1.0);
  t.set("ball_x", 0.03);  // 0.03 > 0.05 - 0.025
  EXPECT_EQ(t.reward(), 0.0);
  t.set("ball_x", 0.0);
  t.set("ball_z", 0.0);
  EXPECT_EQ(t.reward(), 0.0);
}

TEST(BallInCupCatch, ResetRangesContactFree) {
  TaskUnderTest t("ball_in_cup_catch");
  Random random(8);
  for (int i = 0; i < 50; ++i) {
    t.reset(random);
    EXPECT_EQ(t.physics.contact_count(), 0);
    EXPECT_LE(std::abs(t.qpos("ball_x")), 0.2);
    EXPECT_GE(t.qpos("ball_z"), 0.2);
    EXPECT_LE(t.qpos("ball_z"), 0.5);
    EXPECT_EQ(t.qpos("cup_x"), 0.0);
  }
}

TEST(Registry, UnknownTaskNamesItAndTheKnownOnes) {
  try {
    find_task("cartpole_balance_sparse");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("cartpole_balance_sparse"), std::string::npos);
    EXPECT_NE(std::string(error.what()).find("walker_walk"), std::string::npos);
  }
}

TEST(Registry, ControlTimestepsAndSubsteps) {
  // n = control_dt / timestep per the task table.
  const std::pair<const char*, int> expected[] = {{"cartpole_swingup", 1}, {"finger_spin", 2},
                                                  {"reacher_easy", 1},     {"cheetah_run", 1},
                                                  {"walker_walk", 10},     {"ball_in_cup_catch", 10}};
  for (const auto& [name, substeps] : expected) {
    EnvironmentConfig config;
    config.task = name;
    config.render = false;
    Environment env(config);
    EXPECT_EQ(env.substeps(), substeps) << name;
  }
}

}  // namespace
}  // namespace rltsc_sim
