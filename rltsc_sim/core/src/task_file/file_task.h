#pragma once

// The Task a task file describes, its terms resolved against a compiled
// model. Internal to the core library; task_file.cpp reads the file.

#include <memory>
#include <string>

#include "rltsc_sim/physics.h"
#include "rltsc_sim/task.h"
#include "task_file/yaml_reader.h"

namespace rltsc_sim::task_file {

/// The id of the model's element of `type` named `name`; fails at `at`
/// naming the nearest names of that kind if there is none.
int find_named(const At& at, const Physics& physics, mjtObj type, const char* kind, const std::string& name);

/// Builds the task from the file's root map (observation, reward,
/// termination, reset, settle, actuators) against `physics`. Fails through
/// At::fail naming the key for an unknown term or a name the model lacks.
/// With `summary`, writes what describe_task prints.
std::unique_ptr<Task> build_file_task(const At& root, const Physics& physics, std::string* summary = nullptr);

}  // namespace rltsc_sim::task_file
