// The plugin route end to end: a task file naming a class in this package's
// library, loaded by rltsc_sim as rltsc_train and the simulator node do.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "rltsc_sim/environment.h"
#include "rltsc_sim/task_file.h"

namespace {

const std::string kTaskFile = std::string(TASK_FILE_DIR) + "/cartpole_energy.yaml";

rltsc_sim::Environment state_only(const std::string& task) {
  rltsc_sim::EnvironmentConfig config;
  config.task = task;
  config.render = false;
  return rltsc_sim::Environment(config);
}

TEST(TaskPlugin, ATaskFileLoadsTheClassFromThisPackagesLibrary) {
  const rltsc_sim::TaskInfo info = rltsc_sim::load_task_file(kTaskFile);
  EXPECT_EQ(info.name, "cartpole_energy");
  EXPECT_EQ(info.state_dim, 5);
  EXPECT_NE(rltsc_sim::describe_task(info).find("plugin: librltsc_example_tasks.so:CartpoleEnergy"),
            std::string::npos);
}

TEST(TaskPlugin, TheClassesRewardAndResetRun) {
  rltsc_sim::Environment env = state_only(kTaskFile);
  EXPECT_EQ(env.spec().episode_agent_steps, 63);  // the file's 500 control steps at repeat 8
  const rltsc_sim::TimeStep first = env.reset(3);
  // The class's reset: hanging down within 0.1 rad.
  EXPECT_LT(first.state[1], -std::cos(0.1) + 1e-9);
  // Hanging at rest: energy -g/2, so the reward per control step is
  // 1 / (1 + g^2) and a step of 8 sums about 8 of them.
  const rltsc_sim::TimeStep next = env.step({0.0});
  EXPECT_NEAR(next.reward, 8.0 / (1.0 + 9.81 * 9.81), 0.01);
}

TEST(TaskPlugin, TheClassesTerminationEndsTheEpisodeWithDiscountZero) {
  rltsc_sim::Environment env = state_only(kTaskFile);
  rltsc_sim::TimeStep step = env.reset(1);
  int steps = 0;
  while (!step.last()) {
    step = env.step({1.0});  // full force one way: off the rail's middle
    ++steps;
  }
  EXPECT_LT(steps, env.spec().episode_agent_steps);
  EXPECT_EQ(step.discount, 0.0);
  EXPECT_GT(std::abs(step.state[0]), 1.2);
}

TEST(TaskPlugin, AMissingClassOrLibraryIsRefusedByName) {
  const std::string dir = ::testing::TempDir();
  auto error_of = [&](const std::string& plugin) -> std::string {
    const std::string path = dir + "/bad_plugin.yaml";
    std::ofstream(path) << "name: bad\nmodel: package://rltsc_sim/mjcf/cartpole.xml\ncontrol_timestep: 0.01\n"
                        << "plugin: " << plugin << "\n";
    try {
      rltsc_sim::load_task_file(path);
    } catch (const rltsc_sim::TaskFileError& error) {
      return error.what();
    }
    return "(no error)";
  };
  EXPECT_NE(error_of("librltsc_example_tasks.so:NoSuchTask").find("has no task class 'NoSuchTask'"),
            std::string::npos);
  EXPECT_NE(error_of("libno_such_library.so:CartpoleEnergy").find("does not load"), std::string::npos);
  EXPECT_NE(error_of("librltsc_example_tasks.so").find("is not LIBRARY:CLASS"), std::string::npos);
}

}  // namespace
