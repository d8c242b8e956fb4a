// rltsc_task: check a task file before training on it, or turn a URDF into
// an MJCF to write one over.
//
//   rltsc_task check FILE.yaml         validate; print spec, terms, reset
//   rltsc_task from-urdf ROBOT.urdf OUT.xml
//   rltsc_task list                    the registered tasks
//   rltsc_task check-model FILE.mjb    load a compiled model, forward and step it
//                                      (a simulator runs this on a model it receives,
//                                      in a process of its own, before loading it)

#include <mujoco/mujoco.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>

#include "rltsc_sim/environment.h"
#include "rltsc_sim/physics.h"
#include "rltsc_sim/task_file.h"

namespace {

int usage(int code) {
  (code ? std::cerr : std::cout)
      << "usage: rltsc_task check FILE.yaml\n"
         "       rltsc_task from-urdf ROBOT.urdf OUT.xml\n"
         "       rltsc_task list\n"
         "check: loads the task file and its model, resolves every name, runs one seeded reset\n"
         "and one zero-action step, and prints the spec, observation terms, reward and reset.\n"
         "from-urdf: converts through MuJoCo (mj_loadXML, mj_saveLastXML). MuJoCo's URDF import\n"
         "makes no actuators or cameras: add them to OUT.xml (docs/tasks.md shows how).\n";
  return code;
}

int check(const std::string& path) {
  const rltsc_sim::TaskInfo info = rltsc_sim::load_task_file(path);
  std::cout << rltsc_sim::describe_task(info);
  // One episode start and one step, as a trainer would begin: a reset that
  // cannot run or a NaN state shows here, not an hour into a run.
  rltsc_sim::EnvironmentConfig config;
  config.task_info = std::make_shared<rltsc_sim::TaskInfo>(info);
  config.render = false;
  rltsc_sim::Environment env(config);
  const rltsc_sim::TimeStep first = env.reset(0);
  const rltsc_sim::TimeStep next = env.step(std::vector<double>(env.spec().action_dim, 0.0));
  for (double value : first.state) {
    if (!std::isfinite(value)) throw std::runtime_error("the first state observation has a non-finite value");
  }
  if (!std::isfinite(next.reward)) throw std::runtime_error("the reward after one step is not finite");
  std::printf("seeded reset and one zero-action step: reward %.6g, %d agent steps per episode\n", next.reward,
              env.spec().episode_agent_steps);
  std::printf("ok: %s\n", path.c_str());
  return 0;
}

int check_model(const std::string& path) {
  rltsc_sim::Physics physics(path);
  for (int i = 0; i < 10; ++i) physics.step(1);
  std::printf("ok: %s (%d bodies, %d actuators)\n", path.c_str(), physics.model()->nbody,
              physics.model()->nu);
  return 0;
}

int from_urdf(const std::string& urdf, const std::string& out) {
  const rltsc_sim::UrdfConversion found = rltsc_sim::from_urdf(urdf, out);
  std::printf("%s: %d bodies, %d joints, %d geoms, %d actuators, %d cameras\n", urdf.c_str(), found.bodies,
              found.joints, found.geoms, found.actuators, found.cameras);
  std::printf("wrote %s; add <actuator> and <camera> elements before writing a task file over it\n",
              out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string command = argc > 1 ? argv[1] : "";
  try {
    if (command == "-h" || command == "--help") return usage(0);
    if (command == "check" && argc == 3) return check(argv[2]);
    if (command == "from-urdf" && argc == 4) return from_urdf(argv[2], argv[3]);
    if (command == "check-model" && argc == 3) return check_model(argv[2]);
    if (command == "list" && argc == 2) {
      for (const auto& info : rltsc_sim::registered_tasks()) std::cout << info.name << "\n";
      return 0;
    }
    return usage(2);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "rltsc_task: %s\n", error.what());
    return 1;
  }
}
