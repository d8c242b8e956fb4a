// Task files: the three suite tasks written as files match their C++
// classes; the vocabulary's terms against hand-computed values; and every
// kind of bad file is refused with a message naming the file and key.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include "rltsc_sim/environment.h"
#include "rltsc_sim/task_file.h"

namespace rltsc_sim {
namespace {

namespace fs = std::filesystem;

std::string suite_task_file(const std::string& name) {
  return std::string(RLTSC_SOURCE_DIR) + "/config/task_files/" + name + ".yaml";
}

EnvironmentConfig state_only(const std::string& task) {
  EnvironmentConfig config;
  config.task = task;
  config.render = false;
  return config;
}

double max_difference(const std::vector<double>& a, const std::vector<double>& b) {
  EXPECT_EQ(a.size(), b.size());
  double worst = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  return worst;
}

class SuiteTaskAsFile : public ::testing::TestWithParam<const char*> {};

TEST_P(SuiteTaskAsFile, SameObservationsRewardsAndDiscountsAsTheClass) {
  Environment by_class(state_only(GetParam()));
  Environment by_file(state_only(suite_task_file(GetParam())));
  ASSERT_EQ(by_file.spec().task, by_class.spec().task);
  ASSERT_EQ(by_file.spec().state_dim, by_class.spec().state_dim);
  ASSERT_EQ(by_file.spec().action_dim, by_class.spec().action_dim);
  ASSERT_EQ(by_file.spec().action_repeat, by_class.spec().action_repeat);
  ASSERT_EQ(by_file.spec().episode_agent_steps, by_class.spec().episode_agent_steps);
  ASSERT_EQ(by_file.spec().control_timestep, by_class.spec().control_timestep);
  std::mt19937_64 actions(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  double reward_sum = 0;
  for (std::uint64_t seed : {1, 2, 3}) {
    TimeStep a = by_class.reset(seed), b = by_file.reset(seed);
    ASSERT_LE(max_difference(a.state, b.state), 1e-12) << "seed " << seed << " reset";
    int steps = 0;
    while (!a.last()) {
      std::vector<double> action(by_class.spec().action_dim);
      for (double& value : action) value = uniform(actions);
      a = by_class.step(action);
      b = by_file.step(action);
      ASSERT_LE(max_difference(a.state, b.state), 1e-12) << "seed " << seed << " step " << steps;
      ASSERT_NEAR(a.reward, b.reward, 1e-12) << "seed " << seed << " step " << steps;
      ASSERT_EQ(a.discount, b.discount);
      ASSERT_EQ(a.step_type, b.step_type);
      reward_sum += a.reward;
      ++steps;
    }
    EXPECT_EQ(steps, by_class.spec().episode_agent_steps);
  }
  // Random actions earn something on each of these: the rewards compared were not all zero.
  EXPECT_GT(reward_sum, 0.0);
}

INSTANTIATE_TEST_SUITE_P(ThreeTasks, SuiteTaskAsFile,
                         ::testing::Values("reacher_easy", "cartpole_swingup", "walker_walk"));

TEST(TaskFile, SuiteFilesRecordTheirSourceAndDigest) {
  const TaskInfo info = load_task_file(suite_task_file("reacher_easy"));
  EXPECT_EQ(info.name, "reacher_easy");
  EXPECT_EQ(info.state_dim, 6);
  EXPECT_EQ(info.camera, "fixed");
  EXPECT_EQ(info.digest.size(), 16u);
  EXPECT_NE(info.file_text.find("reacher"), std::string::npos);
  EXPECT_NE(describe_task(info).find("[2, 4) offset"), std::string::npos) << describe_task(info);
  // Another file's digest differs; the same file's does not, nor do its comments.
  EXPECT_EQ(load_task_file(suite_task_file("reacher_easy")).digest, info.digest);
  EXPECT_NE(load_task_file(suite_task_file("cartpole_swingup")).digest, info.digest);
  const std::string dir = std::string(RLTSC_SOURCE_DIR) + "/config/task_files";
  EXPECT_EQ(load_task_text("# a comment\n" + info.file_text, "x.yaml", dir).digest, info.digest);
  std::string changed = info.file_text;
  changed.replace(changed.find("0.06"), 4, "0.07");
  EXPECT_NE(load_task_text(changed, "x.yaml", dir).digest, info.digest);
}

TEST(TaskFile, ArmReachMapsCommandsToRadiansAndDefinesSuccess) {
  const TaskInfo info = load_task_file(suite_task_file("arm_reach"));
  EXPECT_EQ(info.success_return, 200.0);
  // command: ctrl, the servos' ranges: shoulder over [-0.17, 1.9] rad.
  ASSERT_EQ(info.command_scale.size(), 3u);
  EXPECT_NEAR(info.command_offset[1] + info.command_scale[1] * -1.0, -0.17, 1e-12);
  EXPECT_NEAR(info.command_offset[1] + info.command_scale[1] * 1.0, 1.9, 1e-12);
}

// A folder of task files and models written by the test.
class TaskFileFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("rltsc_task_files_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    // A slider with a motor over [0, 4], a free box and a mocap target.
    write("slider.xml", R"(<mujoco>
  <option timestep="0.01"/>
  <worldbody>
    <camera name="top" pos="0 0 3"/>
    <body name="cart" pos="0 0 1">
      <joint name="slide" type="slide" axis="1 0 0" limited="true" range="-2 2"/>
      <geom name="cart" type="box" size="0.1 0.1 0.1" mass="1"/>
      <site name="tip" pos="0.1 0 0"/>
    </body>
    <body name="box" pos="0 0 3">
      <freejoint name="box_free"/>
      <geom type="box" size="0.05 0.05 0.05" mass="0.1" contype="0" conaffinity="0"/>
    </body>
    <body name="goal" mocap="true" pos="0 0 1">
      <geom type="sphere" size="0.02" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="push" joint="slide" ctrllimited="true" ctrlrange="0 4"/>
  </actuator>
</mujoco>)");
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  // A valid file with `extra` appended (later keys of the same name are errors in YAML).
  std::string slider_task(const std::string& body) {
    return write("slider.yaml", "name: slider\nmodel: slider.xml\ncontrol_timestep: 0.02\n" + body);
  }
  std::string error_of(const std::string& path) {
    try {
      load_task_file(path);
    } catch (const TaskFileError& error) {
      return error.what();
    }
    return "(no error)";
  }

  fs::path dir_;
};

const char* const kSliderBody = R"(observation:
  - joint_positions: [slide]
  - joint_velocities: all
reward: {tolerance: {of: {joint_position: slide}, bounds: [0.5, 1], margin: 0.5, sigmoid: linear, value_at_margin: 0}}
)";

TEST_F(TaskFileFolder, ActionsMapOntoTheActuatorsCtrlrange) {
  Environment env(state_only(slider_task(kSliderBody)));
  EXPECT_EQ(env.spec().action_dim, 1);
  EXPECT_EQ(env.spec().action_low, std::vector<double>{-1.0});
  EXPECT_EQ(env.spec().action_high, std::vector<double>{1.0});
  env.reset(1);
  for (const auto& [action, ctrl] :
       std::vector<std::pair<double, double>>{{-1, 0}, {0, 2}, {0.5, 3}, {1, 4}}) {
    env.step({action});
    EXPECT_DOUBLE_EQ(env.physics().data()->ctrl[0], ctrl) << "action " << action;
  }
}

TEST_F(TaskFileFolder, ActuatorRangeOverridesTheModels) {
  Environment env(
      state_only(slider_task(std::string(kSliderBody) + "actuators: [{name: push, range: [1, 2]}]\n")));
  env.reset(1);
  env.step({-1});
  EXPECT_DOUBLE_EQ(env.physics().data()->ctrl[0], 1.0);
  env.step({1});
  EXPECT_DOUBLE_EQ(env.physics().data()->ctrl[0], 2.0);
}

TEST_F(TaskFileFolder, EpisodeLengthAndActionRepeatSetTheEpisode) {
  // 10 control steps at repeat 3: agent steps of 3, 3, 3 and 1.
  Environment env(
      state_only(slider_task(std::string(kSliderBody) + "episode_length: 10\naction_repeat: 3\n")));
  EXPECT_EQ(env.spec().episode_agent_steps, 4);
  TimeStep step = env.reset(1);
  int steps = 0;
  while (!step.last()) {
    step = env.step({0});
    ++steps;
  }
  EXPECT_EQ(steps, 4);
  EXPECT_NEAR(env.physics().data()->time, 10 * 0.02, 1e-12);
  EXPECT_EQ(step.discount, 1.0);  // a time limit
}

TEST_F(TaskFileFolder, TerminationEndsTheEpisodeWithDiscountZero) {
  // The motor pushes the cart right at full force; it ends past x = 0.2.
  Environment env(state_only(
      slider_task(std::string(kSliderBody) + "termination: {of: {joint_position: slide}, above: 0.2}\n")));
  TimeStep step = env.reset(1);
  int steps = 0;
  while (!step.last() && steps < 1000) {
    step = env.step({1});
    ++steps;
    if (!step.last()) EXPECT_EQ(step.discount, 1.0);
  }
  EXPECT_TRUE(step.last());
  EXPECT_LT(steps, 1000);
  EXPECT_EQ(step.discount, 0.0);
  EXPECT_GT(step.state[0], 0.2);
  EXPECT_THROW(env.step({0}), std::logic_error);
}

TEST_F(TaskFileFolder, RewardTermsMatchHandComputedValues) {
  // Linear tolerance on the slide position over [0.5, 1] with margin 0.5,
  // value 0 at the margin: 1 - d/0.5 below 0.5.
  const std::string path = slider_task(kSliderBody);
  const TaskInfo info = load_task_file(path);
  Physics physics(info.mjcf_path);
  const auto task = info.make(physics);
  for (const auto& [x, expected] :
       std::vector<std::pair<double, double>>{{0.75, 1}, {0.25, 0.5}, {0, 0}, {1.25, 0.5}}) {
    physics.set_joint_position(physics.joint_id("slide"), x);
    mj_forward(physics.model(), physics.data());
    EXPECT_NEAR(task->reward(physics), expected, 1e-12) << "x = " << x;
  }
}

TEST_F(TaskFileFolder, QuantitiesInAFrameAndCombinations) {
  // tip is 0.1 m right of the cart; the goal mocap sits at (0, 0, 1).
  const std::string path = slider_task(R"(observation:
  - positions: {of: [site/tip], frame: body/cart}
  - offset: {from: site/tip, to: body/goal}
  - quantity: {sum: [{height: site/tip}, 2], weights: [3, 0.5]}
  - quantity: {coordinate: {of: site/tip, axis: x}}
  - heights: [body/box]
reward: {product: [{affine: {of: {distance: {from: site/tip, to: body/goal}}, scale: 2, offset: 1}}, 0.5]}
)");
  const TaskInfo info = load_task_file(path);
  EXPECT_EQ(info.state_dim, 3 + 3 + 1 + 1 + 1);
  Physics physics(info.mjcf_path);
  const auto task = info.make(physics);
  physics.set_joint_position(physics.joint_id("slide"), 0.4);
  mj_forward(physics.model(), physics.data());
  const std::vector<double> obs = task->state_observation(physics);
  const std::vector<double> expected = {0.1, 0, 0, -0.5, 0, 0, 3 * 1.0 + 0.5 * 2, 0.5, 3.0};
  ASSERT_EQ(obs.size(), expected.size());
  for (std::size_t i = 0; i < obs.size(); ++i) EXPECT_NEAR(obs[i], expected[i], 1e-12) << "index " << i;
  EXPECT_NEAR(task->reward(physics), (2 * 0.5 + 1) * 0.5, 1e-12);
}

TEST_F(TaskFileFolder, ResetsDrawInTheFilesOrderAndStayInTheirBounds) {
  const std::string path = slider_task(std::string(kSliderBody) + R"(reset:
  - joint_position: slide
    uniform: range
  - place: box
    box: {low: [-1, -1, 2], high: [1, 1, 2.5]}
  - place: goal
    polar: {angle: [0, 2pi], radius: [0.3, 0.3]}
)");
  Environment env(state_only(path));
  Random random(5);
  for (int episode = 0; episode < 20; ++episode) {
    env.reset(episode);
    const mjData* d = env.physics().data();
    random.seed(episode);
    // The draws, by hand, in the file's order.
    const double slide = random.uniform(-2, 2);
    double box[3];
    for (double& x : box) x = 0;
    box[0] = random.uniform(-1, 1);
    box[1] = random.uniform(-1, 1);
    box[2] = random.uniform(2, 2.5);
    const double angle = random.uniform(0, 2 * M_PI), radius = random.uniform(0.3, 0.3);
    EXPECT_DOUBLE_EQ(d->qpos[0], slide);
    for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(d->qpos[1 + i], box[i]);
    EXPECT_DOUBLE_EQ(d->mocap_pos[0], radius * std::cos(angle));
    EXPECT_DOUBLE_EQ(d->mocap_pos[1], radius * std::sin(angle));
    EXPECT_DOUBLE_EQ(d->mocap_pos[2], 1.0);  // the axis it does not draw keeps the model's value
  }
}

TEST_F(TaskFileFolder, SettleStepsThePhysicsAndRestartsTheClock) {
  // The free box falls for 50 steps of 0.01 s from z = 3: about 0.5 * 9.81 * 0.25 m lower.
  Environment env(state_only(slider_task(std::string(kSliderBody) + "settle: 50\n")));
  const TimeStep first = env.reset(1);
  EXPECT_EQ(env.physics().data()->time, 0.0);
  EXPECT_NEAR(env.physics().data()->qpos[3], 3 - 0.5 * 9.81 * 0.25, 0.05);
  EXPECT_EQ(first.sim_time, 0.0);
}

TEST_F(TaskFileFolder, TheFilesCameraAndImageSizeAreTheDefaults) {
  EnvironmentConfig config;
  config.task = slider_task(std::string(kSliderBody) + "camera: {name: top, width: 32, height: 24}\n");
  Environment env(config);
  EXPECT_EQ(env.config().camera, "top");
  EXPECT_EQ(env.camera_id(), 0);
  const TimeStep first = env.reset(1);
  EXPECT_EQ(first.frame.width, 32);
  EXPECT_EQ(first.frame.height, 24);
  config.image_width = config.image_height = 16;  // the config's own wins
  EXPECT_EQ(Environment(config).spec().image_width, 16);
}

struct BadFile {
  const char* what;
  std::string body;     // appended to "name: slider\nmodel: slider.xml\ncontrol_timestep: 0.02\n"
  std::string message;  // a part of the error
};

TEST_F(TaskFileFolder, BadFilesAreRefusedNamingTheKeyAndProblem) {
  const std::vector<BadFile> cases = {
      {"unknown top-level key", std::string(kSliderBody) + "rewrd: 1\n",
       "unknown key 'rewrd' (nearest: reward"},
      {"unknown term", "observation: [{joint_angles: [slide]}]\nreward: 1\n",
       "needs one of: joint_positions"},
      {"unknown joint", "observation: [{joint_positions: [slid]}]\nreward: 1\n",
       "key 'observation[0].joint_positions': the model has no joint named 'slid' (nearest: slide"},
      {"wrong type", std::string(kSliderBody) + "action_repeat: four\n",
       "key 'action_repeat': 'four' is not a number"},
      {"bounds low above high",
       "observation: [{joint_positions: [slide]}]\nreward: {tolerance: {of: 1, bounds: [2, 1]}}\n",
       "key 'reward.tolerance.bounds': low 2 is above high 1"},
      {"empty observation", "observation: []\nreward: 1\n", "the state observation is empty"},
      {"missing reward", "observation: [{joint_positions: [slide]}]\n", "the key 'reward' is missing"},
      {"range of an unlimited joint",
       std::string(kSliderBody) + "reset: [{joint_position: box_free, uniform: range}]\n",
       "ball or free joint"},
      {"bad sigmoid",
       "observation: [{joint_positions: all}]\nreward: {tolerance: {of: 1, bounds: [0, 1], sigmoid: "
       "gauss}}\n",
       "unknown sigmoid 'gauss' (nearest: gaussian"},
      {"value_at_margin out of range",
       "observation: [{joint_positions: all}]\nreward: {tolerance: {of: 1, bounds: [0, 1], value_at_margin: "
       "1.5}}\n",
       "value_at_margin 1.5 is outside"},
      {"unknown camera", std::string(kSliderBody) + "camera: side\n", "no camera named 'side' (nearest: top"},
      {"unplaceable body",
       std::string(kSliderBody) + "reset: [{place: cart, box: {low: [0,0,0], high: [1,1,1]}}]\n",
       "neither a mocap body nor on a free joint"},
      {"two distributions",
       std::string(kSliderBody) + "reset: [{joint_position: slide, uniform: [0, 1], value: 2}]\n",
       "has both 'uniform' and 'value'"},
      {"NaN", std::string(kSliderBody) + "episode_length: .nan\n", "NaN is not allowed"},
      {"ambiguous name", "observation: [{heights: [cart]}]\nreward: 1\n",
       "names more than one kind of element"},
  };
  for (const BadFile& c : cases) {
    const std::string message = error_of(slider_task(c.body));
    EXPECT_NE(message.find(c.message), std::string::npos) << c.what << ": " << message;
    EXPECT_NE(message.find("slider.yaml"), std::string::npos) << c.what << ": " << message;
    EXPECT_NE(message.find(", line "), std::string::npos) << c.what << ": " << message;
  }
}

TEST_F(TaskFileFolder, ARandomizeBlockSetsTheTasksDefaultsAndBadOnesAreRefusedByLine) {
  const std::string path = slider_task(std::string(kSliderBody) + R"(randomize:
  seed: 3
  visual:
    level: color_hard
    strength: 0.5
    groups:
      cart: {geoms: [cart], distinct: true}
  physics:
    mass: [0.8, 1.2]
    latency: [0, 2]
)");
  const TaskInfo info = load_task_file(path);
  EXPECT_EQ(info.randomize.seed, 3u);
  EXPECT_EQ(info.randomize.visual.level, "color_hard");
  EXPECT_DOUBLE_EQ(info.randomize.visual.strength, 0.5);
  ASSERT_EQ(info.randomize.visual.groups.size(), 1u);
  EXPECT_EQ(info.randomize.visual.groups[0].geoms, std::vector<std::string>{"cart"});
  EXPECT_TRUE(info.randomize.visual.groups[0].distinct);
  EXPECT_DOUBLE_EQ(info.randomize.physics.mass.high, 1.2);
  EXPECT_EQ(info.randomize.physics.latency_max, 2);
  // The file's defaults are what an environment of it draws; a config key overrides one.
  EnvironmentConfig config;
  config.task = path;
  Environment env(config);
  const int cart = mj_name2id(env.physics().model(), mjOBJ_GEOM, "cart");
  const float before = env.physics().model()->geom_rgba[4 * cart];
  env.reset(0);
  EXPECT_NE(env.physics().model()->geom_rgba[4 * cart], before);
  EXPECT_EQ(env.randomization().visual.level, "color_hard");
  config.randomize = {{"visual.level", "none"}};
  EXPECT_EQ(Environment(config).randomization().visual.level, "none");

  const std::vector<BadFile> cases = {
      {"unknown level", std::string(kSliderBody) + "randomize: {visual: {level: plaid}}\n",
       "randomize.visual.level 'plaid': unknown level"},
      {"a group naming no geom",
       std::string(kSliderBody) + "randomize: {visual: {groups: {cart: {geoms: [nothing]}}}}\n",
       "randomize.visual.groups.cart: the model has no geom 'nothing'"},
      {"low above high", std::string(kSliderBody) + "randomize: {physics: {mass: [1.2, 0.8]}}\n",
       "low is above high"},
      {"unknown key", std::string(kSliderBody) + "randomize: {physics: {massa: [1, 2]}}\n",
       "unknown randomisation key randomize.physics.massa"},
      {"strength", std::string(kSliderBody) + "randomize: {visual: {strength: 3}}\n", "not in [0, 1]"},
  };
  for (const BadFile& c : cases) {
    const std::string message = error_of(slider_task(c.body));
    EXPECT_NE(message.find(c.message), std::string::npos) << c.what << ": " << message;
    EXPECT_NE(message.find(", line "), std::string::npos) << c.what << ": " << message;
  }
}

TEST_F(TaskFileFolder, FilesThatCannotBeReadOrCompiledAreRefused) {
  EXPECT_NE(error_of((dir_ / "nothing.yaml").string()).find("does not exist"), std::string::npos);
  const std::string unparsable = write("broken.yaml", "name: x\nreward: {tolerance: [\n");
  const std::string message = error_of(unparsable);
  EXPECT_NE(message.find("not valid YAML"), std::string::npos) << message;
  EXPECT_NE(message.find("line 3"), std::string::npos) << message;
  write("bad.xml", "<mujoco><worldbody><no_such_element/></worldbody></mujoco>");
  const std::string bad_model = write("bad_model.yaml", "name: x\nmodel: bad.xml\ncontrol_timestep: 0.01\n");
  EXPECT_NE(error_of(bad_model).find("cannot load MJCF"), std::string::npos) << error_of(bad_model);
  const std::string no_model = write("no_model.yaml", "name: x\nmodel: none.xml\ncontrol_timestep: 0.01\n");
  EXPECT_NE(error_of(no_model).find("key 'model'"), std::string::npos) << error_of(no_model);
  const std::string bad_timestep = slider_task(std::string(kSliderBody) + "substeps: 3\n");
  EXPECT_NE(error_of(bad_timestep).find("do not make the control timestep"), std::string::npos)
      << error_of(bad_timestep);
  const std::string bad_name = write("bad_name.yaml", "name: ../up\nmodel: slider.xml\n");
  EXPECT_NE(error_of(bad_name).find("is not a name"), std::string::npos) << error_of(bad_name);
}

TEST_F(TaskFileFolder, AUrdfBecomesAnMjcfThatATaskFileCanUse) {
  // Two links on a revolute joint; MuJoCo's import makes no actuator, so
  // the test adds one, as docs/tasks.md shows, and writes a task over it.
  const std::string urdf = write("two_links.urdf", R"(<robot name="two_links">
  <link name="base"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="arm"><inertial><origin xyz="0 0 0.15"/><mass value="0.5"/><inertia ixx="0.004" iyy="0.004" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.02" length="0.3"/></geometry></collision></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0.05"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="5" velocity="2"/></joint>
</robot>)");
  const std::string mjcf = (dir_ / "two_links.xml").string();
  const UrdfConversion found = from_urdf(urdf, mjcf);
  EXPECT_EQ(found.joints, 1);
  EXPECT_EQ(found.actuators, 0);
  std::ifstream in(mjcf);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_NE(text.find("shoulder"), std::string::npos);
  text.replace(
      text.rfind("</mujoco>"), 9,
      "<actuator><motor name=\"shoulder\" joint=\"shoulder\" ctrlrange=\"-5 5\" ctrllimited=\"true\"/>"
      "</actuator></mujoco>");
  std::ofstream(mjcf) << text;
  const TaskInfo info = load_task_file(write("two_links.yaml",
                                             "name: two_links\nmodel: two_links.xml\nsubsteps: 5\n"
                                             "observation: [{joint_positions: [shoulder]}]\n"
                                             "reward: {upright: body/arm}\n"));
  EXPECT_EQ(info.state_dim, 1);
  Environment env(state_only(info.file));
  env.reset(0);
  env.step({1.0});
  EXPECT_DOUBLE_EQ(env.physics().data()->ctrl[0], 5.0);
  EXPECT_THROW(from_urdf((dir_ / "none.urdf").string(), mjcf), std::runtime_error);
}

TEST(TaskFile, ResolveTaskTakesNamesAndFiles) {
  EXPECT_EQ(resolve_task("finger_spin").name, "finger_spin");
  EXPECT_TRUE(resolve_task("finger_spin").file.empty());
  EXPECT_EQ(resolve_task(suite_task_file("walker_walk")).state_dim, 24);
  EXPECT_THROW(resolve_task("no_such_task"), std::invalid_argument);
  EXPECT_TRUE(is_task_file("a/b.yml"));
  EXPECT_FALSE(is_task_file("cartpole_swingup"));
}

}  // namespace
}  // namespace rltsc_sim
