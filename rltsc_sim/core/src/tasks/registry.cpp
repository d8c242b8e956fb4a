#include <stdexcept>

#include "rltsc_sim/quote_input.h"
#include "rltsc_sim/task.h"
#include "tasks/tasks.h"

namespace rltsc_sim {

Task::ActionMap Task::action_map(const Physics& physics) const {
  const mjModel* model = physics.model();
  ActionMap map;
  for (int a = 0; a < model->nu; ++a) {
    map.actuators.push_back(a);
    const bool limited = model->actuator_ctrllimited[a];
    const double low = limited ? model->actuator_ctrlrange[2 * a] : -1.0;
    const double high = limited ? model->actuator_ctrlrange[2 * a + 1] : 1.0;
    map.offset.push_back((low + high) / 2);
    map.scale.push_back((high - low) / 2);
  }
  return map;
}

const std::vector<TaskInfo>& registered_tasks() {
  static const std::vector<TaskInfo> tasks = {
      tasks::cartpole_swingup(), tasks::finger_spin(), tasks::reacher_easy(),
      tasks::cheetah_run(),      tasks::walker_walk(), tasks::ball_in_cup_catch(),
  };
  return tasks;
}

const TaskInfo& find_task(const std::string& name) {
  std::string known;
  for (const TaskInfo& info : registered_tasks()) {
    if (info.name == name) return info;
    known += (known.empty() ? "" : ", ") + info.name;
  }
  throw std::invalid_argument("unknown task " + quote_input(name) + " (known tasks: " + known + ")");
}

}  // namespace rltsc_sim
