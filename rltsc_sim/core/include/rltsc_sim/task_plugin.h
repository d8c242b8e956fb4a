#pragma once

// A task class of your own, in a shared library of your own package, for
// what a task file's terms cannot say. The task file names it:
//
//   plugin: libmy_tasks.so:MyTask
//
// and keeps the model, timing, camera, command and success keys; the class
// gives the reset, reward, state observation, termination and action map.
// In the library, after the class:
//
//   RLTSC_TASK_PLUGIN(MyTask)
//
// MyTask needs a constructor taking `const rltsc_sim::Physics&` (look up
// names there: the model is compiled when the file loads). docs/tasks.md
// shows a whole package; the loader is rltsc_sim/core/src/task_file/.

#include "rltsc_sim/physics.h"
#include "rltsc_sim/task.h"

/// Bumped when Task's layout or this protocol changes; a library built
/// against another version is refused, not called.
#define RLTSC_TASK_PLUGIN_API_VERSION 1

#define RLTSC_TASK_PLUGIN(CLASS)                                                                   \
  extern "C" int rltsc_task_plugin_api_version_##CLASS() { return RLTSC_TASK_PLUGIN_API_VERSION; } \
  extern "C" rltsc_sim::Task* rltsc_task_plugin_new_##CLASS(const rltsc_sim::Physics& physics) {   \
    return new CLASS(physics);                                                                     \
  }
