#include <stdexcept>

#include "rltsc_sim/quote_input.h"
#include "rltsc_sim/task.h"
#include "tasks/tasks.h"

namespace rltsc_sim {

std::pair<double, double> Task::ctrl_range(const mjModel* model, int actuator) {
  if (!model->actuator_ctrllimited[actuator]) return {-1.0, 1.0};
  return {model->actuator_ctrlrange[2 * actuator], model->actuator_ctrlrange[2 * actuator + 1]};
}

Task::ActionMap Task::action_map(const Physics& physics) const {
  ActionMap map;
  for (int a = 0; a < physics.model()->nu; ++a) {
    const auto [low, high] = ctrl_range(physics.model(), a);
    map.add(a, low, high);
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
