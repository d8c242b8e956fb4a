// Message translations, checked against geometry worked out by hand.

#include <gtest/gtest.h>
#include <tf2/LinearMath/Transform.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "rltsc_sim/ros_conversions.h"

namespace rltsc_sim {
namespace {

EnvironmentConfig config_for(const std::string& task) {
  EnvironmentConfig config;
  config.task = task;
  config.render = false;
  return config;
}

tf2::Transform to_tf(const geometry_msgs::Transform& t) {
  return tf2::Transform(tf2::Quaternion(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w),
                        tf2::Vector3(t.translation.x, t.translation.y, t.translation.z));
}

// Both sets, as a tf listener sees /tf and /tf_static together.
std::vector<geometry_msgs::TransformStamped> all_transforms(const mjModel* m, const mjData* d,
                                                            const FrameNames& names) {
  auto all = make_transforms(m, d, ros::Time(1), names, TransformSet::kMoving);
  const auto fixed = make_transforms(m, d, ros::Time(1), names, TransformSet::kFixed);
  all.insert(all.end(), fixed.begin(), fixed.end());
  return all;
}

// world <- frame, composed along the published parent links.
tf2::Transform world_from(const std::vector<geometry_msgs::TransformStamped>& transforms,
                          const std::string& frame) {
  std::map<std::string, const geometry_msgs::TransformStamped*> by_child;
  for (const auto& t : transforms) by_child[t.child_frame_id] = &t;
  tf2::Transform pose = tf2::Transform::getIdentity();
  for (std::string f = frame; f != "world";) {
    const auto it = by_child.find(f);
    if (it == by_child.end()) {
      ADD_FAILURE() << "no transform to " << f;
      return pose;
    }
    pose = to_tf(it->second->transform) * pose;
    f = it->second->header.frame_id;
  }
  return pose;
}

TEST(RosConversions, ImageIsRgb8TopFirst) {
  Image image{2, 1, {1, 2, 3, 4, 5, 6}};
  const auto msg = to_image_msg(image, ros::Time(1.5), "cam");
  EXPECT_EQ(msg.encoding, "rgb8");
  EXPECT_EQ(msg.step, 6u);
  EXPECT_EQ(msg.width, 2u);
  EXPECT_EQ(msg.data, image.rgb);
  EXPECT_EQ(msg.header.frame_id, "cam");
  EXPECT_EQ(msg.header.stamp, ros::Time(1.5));
}

TEST(RosConversions, ImageMessageRoundTripAndBadImages) {
  const Image image{2, 2, {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12}};
  auto msg = to_image_msg(image, ros::Time(1), "cam");
  EXPECT_EQ(from_image_msg(msg), image);
  // Padded rows (step > 3 * width) are unpadded.
  msg.step = 8;
  msg.data = {1, 2, 3, 4, 5, 6, 0, 0, 7, 8, 9, 10, 11, 12, 0, 0};
  EXPECT_EQ(from_image_msg(msg), image);
  msg.data.pop_back();
  EXPECT_THROW(from_image_msg(msg), std::invalid_argument);
  msg = to_image_msg(image, ros::Time(1), "cam");
  msg.encoding = "bgr8";
  EXPECT_THROW(from_image_msg(msg), std::invalid_argument);
  EXPECT_TRUE(from_image_msg(sensor_msgs::Image()).empty());
}

TEST(RosConversions, CameraInfoFromFovy) {
  Environment env(config_for("cartpole_swingup"));
  const auto info = make_camera_info(env.physics().model(), 0, 84, 84, ros::Time(2), "optical");
  const double focal = 42.0 / std::tan(22.5 * M_PI / 180.0);  // fovy 45 deg
  EXPECT_NEAR(info.K[0], focal, 1e-9);
  EXPECT_NEAR(info.K[4], focal, 1e-9);
  EXPECT_DOUBLE_EQ(info.K[2], 41.5);
  EXPECT_DOUBLE_EQ(info.K[5], 41.5);
  EXPECT_EQ(info.K[8], 1.0);
  EXPECT_EQ(info.distortion_model, "plumb_bob");
  EXPECT_EQ(info.D, std::vector<double>(5, 0.0));
  EXPECT_EQ(info.R[0] + info.R[4] + info.R[8], 3.0);
  EXPECT_EQ(info.P[0], info.K[0]);
  EXPECT_EQ(info.P[2], info.K[2]);
  EXPECT_EQ(info.P[3], 0.0);
  EXPECT_EQ(info.P[10], 1.0);
}

TEST(RosConversions, UnderCameraRandomisationCameraInfoAndTheCameraLinkFollowTheDrawnCamera) {
  Environment fixed(config_for("cartpole_swingup"));
  EnvironmentConfig config = config_for("cartpole_swingup");
  config.randomize = {{"visual.level", "camera"}, {"seed", "2"}};
  config.render = true;  // visual randomisation draws only where frames are rendered
  Environment moved(config);
  fixed.reset(0);
  moved.reset(0);
  const mjModel* model = moved.physics().model();
  const auto info = make_camera_info(model, 0, 84, 84, ros::Time(2), "optical");
  EXPECT_NE(model->cam_fovy[0], fixed.physics().model()->cam_fovy[0]);
  EXPECT_NEAR(info.K[0], 42.0 / std::tan(0.5 * model->cam_fovy[0] * M_PI / 180.0), 1e-9);
  const tf2::Vector3 at_fixed =
      world_from(all_transforms(fixed.physics().model(), fixed.physics().data(), FrameNames{}),
                 "fixed_camera_link")
          .getOrigin();
  const tf2::Vector3 at_moved =
      world_from(all_transforms(model, moved.physics().data(), FrameNames{}), "fixed_camera_link")
          .getOrigin();
  // Within 0.05 x 4.1 m of where it was, and not where it was.
  EXPECT_GT((at_moved - at_fixed).length(), 1e-6);
  EXPECT_LT((at_moved - at_fixed).length(), 0.05 * std::hypot(4.0, 1.0) + 1e-9);
  // Where MuJoCo renders from: the link is at cam_xpos.
  const double* xpos = moved.physics().data()->cam_xpos;
  EXPECT_NEAR(at_moved.x(), xpos[0], 1e-9);
  EXPECT_NEAR(at_moved.y(), xpos[1], 1e-9);
  EXPECT_NEAR(at_moved.z(), xpos[2], 1e-9);
}

TEST(RosConversions, OpticalFrameFollowsRep103) {
  // Cartpole's camera sits at (0, -4, 1) looking along +y: the cart origin
  // (0, 0, 1) is 4 m ahead (+z optical), a point to its right (+x world) is
  // +x optical, a point above it is -y optical.
  Environment env(config_for("cartpole_swingup"));
  env.reset(0);
  const auto transforms = all_transforms(env.physics().model(), env.physics().data(), FrameNames{});
  const tf2::Transform optical = world_from(transforms, "fixed_camera_optical_frame").inverse();
  const tf2::Vector3 ahead = optical * tf2::Vector3(0, 0, 1);
  EXPECT_NEAR(ahead.x(), 0.0, 1e-9);
  EXPECT_NEAR(ahead.y(), 0.0, 1e-9);
  EXPECT_NEAR(ahead.z(), 4.0, 1e-9);
  const tf2::Vector3 right = optical * tf2::Vector3(0.5, 0, 1);
  EXPECT_NEAR(right.x(), 0.5, 1e-9);
  const tf2::Vector3 above = optical * tf2::Vector3(0, 0, 1.5);
  EXPECT_NEAR(above.y(), -0.5, 1e-9);
  // The link frame looks along +x with +z up.
  const tf2::Transform link = world_from(transforms, "fixed_camera_link").inverse();
  EXPECT_NEAR((link * tf2::Vector3(0, 0, 1)).x(), 4.0, 1e-9);
  EXPECT_NEAR((link * tf2::Vector3(0, 0, 1.5)).z(), 0.5, 1e-9);
}

TEST(RosConversions, BodyChainMatchesWorldPoses) {
  Environment env(config_for("walker_walk"));
  env.reset(3);
  env.step(std::vector<double>(6, 0.5));
  const mjModel* m = env.physics().model();
  const mjData* d = env.physics().data();
  FrameNames names{"sim1/"};
  auto transforms = all_transforms(m, d, names);
  for (auto& t : transforms) {  // strip the prefix for world_from()
    if (t.header.frame_id == "sim1/world") t.header.frame_id = "world";
  }
  const int foot = mj_name2id(m, mjOBJ_BODY, "left_foot");
  const tf2::Vector3 origin = world_from(transforms, "sim1/left_foot").getOrigin();
  EXPECT_NEAR(origin.x(), d->xpos[3 * foot], 1e-9);
  EXPECT_NEAR(origin.z(), d->xpos[3 * foot + 2], 1e-9);
  // The tracking camera's link origin is where MuJoCo says the camera is.
  const tf2::Vector3 camera = world_from(transforms, "sim1/side_camera_link").getOrigin();
  EXPECT_NEAR(camera.x(), d->cam_xpos[0], 1e-9);
  EXPECT_NEAR(camera.y(), d->cam_xpos[1], 1e-9);
  EXPECT_NEAR(camera.z(), d->cam_xpos[2], 1e-9);
  // One transform per body but the world, two per camera, and base_link.
  EXPECT_EQ(static_cast<int>(transforms.size()), m->nbody - 1 + 2 * m->ncam + 1);
  // base_link sits on the torso, the walker's root body.
  const tf2::Vector3 base = world_from(transforms, "sim1/base_link").getOrigin();
  const int torso = mj_name2id(m, mjOBJ_BODY, "torso");
  EXPECT_EQ(robot_root_body(m), torso);
  EXPECT_NEAR(base.x(), d->xpos[3 * torso], 1e-9);
  EXPECT_NEAR(base.z(), d->xpos[3 * torso + 2], 1e-9);
}

TEST(RosConversions, FixedTransformsDoNotMoveAndMovingOnesDo) {
  // cartpole: the cart and pole have joints; the camera is fixed in the world.
  Environment env(config_for("cartpole_swingup"));
  env.reset(2);
  const mjModel* m = env.physics().model();
  auto frames = [](const std::vector<geometry_msgs::TransformStamped>& ts) {
    std::vector<std::string> out;
    for (const auto& t : ts) out.push_back(t.header.frame_id + ">" + t.child_frame_id);
    return out;
  };
  const auto fixed =
      make_transforms(m, env.physics().data(), ros::Time(1), FrameNames{}, TransformSet::kFixed);
  const auto moving =
      make_transforms(m, env.physics().data(), ros::Time(1), FrameNames{}, TransformSet::kMoving);
  EXPECT_EQ(frames(moving), (std::vector<std::string>{"world>cart", "cart>pole_1"}));
  EXPECT_EQ(frames(fixed),
            (std::vector<std::string>{"world>fixed_camera_link",
                                      "fixed_camera_link>fixed_camera_optical_frame", "cart>base_link"}));
  for (int k = 0; k < 20; ++k) env.step({1.0});
  const auto fixed_later =
      make_transforms(m, env.physics().data(), ros::Time(2), FrameNames{}, TransformSet::kFixed);
  const auto moving_later =
      make_transforms(m, env.physics().data(), ros::Time(2), FrameNames{}, TransformSet::kMoving);
  for (std::size_t i = 0; i < fixed.size(); ++i) {
    EXPECT_EQ(fixed[i].transform.translation.y, fixed_later[i].transform.translation.y);
    EXPECT_EQ(fixed[i].transform.rotation.w, fixed_later[i].transform.rotation.w);
  }
  EXPECT_NE(moving[0].transform.translation.x, moving_later[0].transform.translation.x);  // the cart slid
  // walker: its side camera tracks the torso, so it moves.
  Environment walker(config_for("walker_walk"));
  walker.reset(0);
  const auto walker_moving = frames(make_transforms(walker.physics().model(), walker.physics().data(),
                                                    ros::Time(1), FrameNames{}, TransformSet::kMoving));
  EXPECT_EQ(
      std::count_if(walker_moving.begin(), walker_moving.end(),
                    [](const std::string& f) { return f.find(">side_camera_link") != std::string::npos; }),
      1);
}

TEST(RosConversions, JointStateNamesAndValues) {
  Environment env(config_for("cartpole_swingup"));
  env.reset(1);
  const auto state = make_joint_state(env.physics().model(), env.physics().data(), ros::Time(1));
  ASSERT_EQ(state.name.size(), 2u);
  EXPECT_EQ(state.name[0], "slider");
  EXPECT_EQ(state.name[1], "hinge_1");
  EXPECT_DOUBLE_EQ(state.position[1], env.physics().data()->qpos[1]);
  EXPECT_EQ(state.velocity.size(), 2u);
  EXPECT_EQ(state.effort.size(), 2u);
}

TEST(RosConversions, SpecMessage) {
  Environment env(config_for("finger_spin"));
  const auto msg = to_spec_msg(env.spec(), "cam0_camera_optical_frame");
  EXPECT_EQ(msg.task, "finger_spin");
  EXPECT_EQ(msg.action_dim, 2);
  EXPECT_EQ(msg.state_dim, 9);
  EXPECT_EQ(msg.action_repeat, 2);
  EXPECT_EQ(msg.episode_agent_steps, 500);
  EXPECT_EQ(msg.camera_frame_id, "cam0_camera_optical_frame");
  const EnvironmentSpec back = from_spec_msg(msg);
  EXPECT_EQ(back.task, env.spec().task);
  EXPECT_EQ(back.action_dim, env.spec().action_dim);
  EXPECT_EQ(back.state_dim, env.spec().state_dim);
  EXPECT_EQ(back.image_width, env.spec().image_width);
  EXPECT_EQ(back.image_height, env.spec().image_height);
  EXPECT_EQ(back.frame_stack, env.spec().frame_stack);
  EXPECT_EQ(back.action_repeat, env.spec().action_repeat);
  EXPECT_DOUBLE_EQ(back.control_timestep, env.spec().control_timestep);
  EXPECT_EQ(back.episode_agent_steps, env.spec().episode_agent_steps);
}

TEST(RosConversions, NegativeSimTimeClampsToZero) {
  EXPECT_EQ(to_ros_time(-1.0), ros::Time(0));
  EXPECT_EQ(to_ros_time(2.25), ros::Time(2.25));
}

}  // namespace
}  // namespace rltsc_sim
