#pragma once

#include <mujoco/mujoco.h>

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "rltsc_sim/task.h"

namespace rltsc_sim {

/// A task file that cannot be used: one message naming the file, the line
/// and column where they are known, the key and the problem.
class TaskFileError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// True for a task given as a file rather than a registered name: anything
/// ending in .yaml or .yml.
bool is_task_file(const std::string& name_or_file);

/// Reads, checks and compiles a task file (docs/tasks.md): the YAML, its
/// MJCF (a path relative to the file, or package://PKG/PATH), and every
/// name in it against the compiled model. Throws TaskFileError.
TaskInfo load_task_file(const std::string& path);

/// The same from the file's text, as a remote load_task sends it:
/// `base_dir` is where relative paths in it start; a `model_path` given
/// replaces the file's model (a compiled .mjb the sender made).
TaskInfo load_task_text(const std::string& yaml_text, const std::string& file_label,
                        const std::string& base_dir, const std::string& model_path = "");

/// The task's model compiled by MuJoCo (mj_saveModel): every include, mesh
/// and texture in one buffer, loadable where none of its files are.
std::vector<std::uint8_t> compiled_model(const TaskInfo& info);

/// What from_urdf found in the URDF.
struct UrdfConversion {
  int bodies = 0, joints = 0, geoms = 0, actuators = 0, cameras = 0;
};
/// Converts a URDF into MJCF through MuJoCo itself (mj_loadXML reads URDF,
/// mj_saveLastXML writes what it compiled). MuJoCo 2.2 makes no actuators
/// or cameras from a URDF: add them to `mjcf_out` (docs/tasks.md).
/// std::runtime_error with MuJoCo's message.
UrdfConversion from_urdf(const std::string& urdf, const std::string& mjcf_out);

/// A registered task by name, or a task file by path (is_task_file);
/// std::invalid_argument (TaskFileError for files) naming the problem.
TaskInfo resolve_task(const std::string& name_or_file);

/// What `rltsc_task check` prints: the spec, the observation's terms with
/// their index ranges, the reward's expression and the reset's draws.
std::string describe_task(const TaskInfo& info);

/// FNV-1a 64-bit digest, as 16 hex digits, of the task file's parsed YAML
/// and of the compiled model (mj_saveModel's bytes: the MJCF, its includes,
/// meshes and textures). Any changed value changes it; comments do not.
std::string task_file_digest(const std::string& yaml_text, const mjModel* model);

}  // namespace rltsc_sim
