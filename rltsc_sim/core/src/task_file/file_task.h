#pragma once

// The Task a task file describes, its terms resolved against a compiled
// model. Internal to the core library; task_file.cpp reads the file.

#include <memory>
#include <string>

#include "rltsc_sim/physics.h"
#include "rltsc_sim/task.h"
#include "task_file/yaml_reader.h"

namespace rltsc_sim::task_file {

/// Builds the task from the file's root map (observation, reward,
/// termination, reset, settle, actuators) against `physics`. Fails through
/// At::fail naming the key for an unknown term or a name the model lacks.
/// With `summary`, writes what describe_task prints.
std::unique_ptr<Task> build_file_task(const At& root, const Physics& physics, std::string* summary = nullptr);

}  // namespace rltsc_sim::task_file
