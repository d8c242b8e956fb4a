#include <stdexcept>

#include "rltsc_sim/task.h"
#include "tasks/tasks.h"

namespace rltsc_sim {

const std::vector<TaskInfo>& registered_tasks() {
  // name, MJCF file, control timestep (s), action repeat, state dim, factory
  static const std::vector<TaskInfo> tasks = {
      {"cartpole_swingup", "cartpole.xml", 0.01, 8, 5, tasks::make_cartpole_swingup},
      {"finger_spin", "finger.xml", 0.02, 2, 9, tasks::make_finger_spin},
      {"reacher_easy", "reacher.xml", 0.02, 4, 6, tasks::make_reacher_easy},
      {"cheetah_run", "cheetah.xml", 0.01, 4, 17, tasks::make_cheetah_run},
      {"walker_walk", "walker.xml", 0.025, 2, 24, tasks::make_walker_walk},
      {"ball_in_cup_catch", "ball_in_cup.xml", 0.02, 4, 8, tasks::make_ball_in_cup_catch},
  };
  return tasks;
}

const TaskInfo& find_task(const std::string& name) {
  std::string known;
  for (const TaskInfo& info : registered_tasks()) {
    if (info.name == name) return info;
    known += (known.empty() ? "" : ", ") + info.name;
  }
  throw std::invalid_argument("unknown task '" + name + "' (known tasks: " + known + ")");
}

}  // namespace rltsc_sim
