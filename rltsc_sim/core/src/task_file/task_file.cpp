// Task files: a task described in YAML over an MJCF model, loaded at run
// time. The terms are in file_task.cpp; this file reads the top level,
// finds and compiles the model, and makes the TaskInfo.

#include "rltsc_sim/task_file.h"

#include <dlfcn.h>
#include <mujoco/mujoco.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <sstream>

#include "randomization/visual_randomizer.h"
#include "rltsc_sim/physics.h"
#include "rltsc_sim/quote_input.h"
#include "rltsc_sim/share_dir.h"
#include "rltsc_sim/task_plugin.h"
#include "task_file/file_task.h"
#include "task_file/yaml_reader.h"

namespace rltsc_sim {

namespace fs = std::filesystem;
using task_file::At;

namespace {

constexpr std::uintmax_t kMaxTaskFileBytes = 1u << 20;
constexpr int kMaxEpisodeControlSteps = 1000000;
constexpr int kMaxSubsteps = 10000;

std::string read_whole_file(const std::string& path, std::uintmax_t limit, const char* what) {
  std::error_code error;
  if (!fs::exists(path, error))
    throw TaskFileError(std::string(what) + " " + task_file::file_label(path) + " does not exist");
  if (!fs::is_regular_file(path, error))
    throw TaskFileError(std::string(what) + " " + task_file::file_label(path) + " is not a regular file");
  if (fs::file_size(path, error) > limit)
    throw TaskFileError(std::string(what) + " " + task_file::file_label(path) + " is over " +
                        std::to_string(limit >> 10) + " KiB");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw TaskFileError(std::string(what) + " " + task_file::file_label(path) + " cannot be read");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

/// package://PKG/PATH: share/PKG/PATH of this devel or install space (the
/// MJCF folder's own override, $RLTSC_MJCF_DIR, holds for rltsc_sim/mjcf).
std::string resolve_model_path(const At& at, const std::string& base_dir) {
  const std::string model = at.text();
  const std::string scheme = "package://";
  if (model.rfind(scheme, 0) == 0) {
    const std::string rest = model.substr(scheme.size());
    const auto slash = rest.find('/');
    const auto second = slash == std::string::npos ? std::string::npos : rest.find('/', slash + 1);
    if (slash == std::string::npos || second == std::string::npos)
      at.fail(quote_input(model) + " is not package://PACKAGE/FOLDER/FILE");
    const std::string package = rest.substr(0, slash);
    const std::string folder = rest.substr(slash + 1, second - slash - 1);
    const char* env =
        package == "rltsc_sim" && folder == "mjcf" ? "RLTSC_MJCF_DIR" : "RLTSC_TASK_PACKAGE_DIR";
    try {
      return find_share_dir(package, folder, env) + "/" + rest.substr(second + 1);
    } catch (const std::runtime_error& error) {
      at.fail(error.what());
    }
  }
  const fs::path path(model);
  return (path.is_absolute() ? path : fs::path(base_dir) / path).lexically_normal().string();
}

std::uint64_t fnv1a(const std::string& bytes, std::uint64_t hash) {
  for (unsigned char c : bytes) {
    hash ^= c;
    hash *= 0x100000001b3ULL;
  }
  return hash;
}

// mj_saveModel's bytes. Through a file: a buffer of mj_sizeModel bytes
// ends in padding that mj_loadModel refuses ("Model file is too large").
std::vector<std::uint8_t> model_bytes(const mjModel* model) {
  char path[] = "/tmp/rltsc_model_XXXXXX";
  const int fd = mkstemp(path);
  if (fd < 0) throw std::runtime_error("cannot create a temporary file for the compiled model");
  close(fd);
  mj_saveModel(model, path, nullptr, 0);
  std::ifstream in(path, std::ios::binary);
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::remove(path);
  if (bytes.empty()) throw std::runtime_error("MuJoCo wrote no compiled model");
  return bytes;
}

std::string digest_text(std::uint64_t hash) {
  char text[17];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(hash));
  return text;
}

using PluginFactory = Task* (*)(const Physics&);

// plugin: LIBRARY:CLASS. The library is looked for as given (absolute, or
// by the loader's own search: LD_LIBRARY_PATH, ld.so.cache), beside the task
// file, and in the lib folder of each $CMAKE_PREFIX_PATH entry (a catkin
// workspace's devel or install space). It stays loaded for the process.
PluginFactory load_plugin(const At& at, const std::string& base_dir) {
  const std::string spec = at.text();
  const auto colon = spec.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == spec.size())
    at.fail(quote_input(spec) + " is not LIBRARY:CLASS (e.g. libmy_tasks.so:MyTask)");
  const std::string library = spec.substr(0, colon), class_name = spec.substr(colon + 1);
  if (!std::regex_match(class_name, std::regex("[A-Za-z_][A-Za-z0-9_]*")))
    at.fail(quote_input(class_name) + " is not a C++ class name");
  std::vector<std::string> candidates;
  if (fs::path(library).is_absolute()) {
    candidates.push_back(library);
  } else {
    candidates.push_back((fs::path(base_dir) / library).string());
    if (const char* prefixes = std::getenv("CMAKE_PREFIX_PATH")) {
      std::istringstream list(prefixes);
      for (std::string prefix; std::getline(list, prefix, ':');) {
        if (!prefix.empty()) candidates.push_back((fs::path(prefix) / "lib" / library).string());
      }
    }
    if (library.find('/') == std::string::npos) candidates.push_back(library);  // the loader's own search
  }
  void* handle = nullptr;
  std::string errors;
  for (const std::string& candidate : candidates) {
    std::error_code error;
    const bool is_path = candidate.find('/') != std::string::npos;
    if (is_path && !fs::exists(candidate, error)) continue;
    handle = dlopen(candidate.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle) break;
    errors += std::string("\n  ") + dlerror();
  }
  if (!handle) {
    std::string searched;
    for (const std::string& candidate : candidates) searched += "\n  " + candidate;
    at.fail("plugin library " + quote_input(library) + " does not load" +
            (errors.empty() ? " (not found; searched:" + searched + ")" : ":" + errors));
  }
  using Version = int (*)();
  const auto version =
      reinterpret_cast<Version>(dlsym(handle, ("rltsc_task_plugin_api_version_" + class_name).c_str()));
  const auto factory =
      reinterpret_cast<PluginFactory>(dlsym(handle, ("rltsc_task_plugin_new_" + class_name).c_str()));
  if (!version || !factory)
    at.fail("plugin library " + quote_input(library) + " has no task class " + quote_input(class_name) +
            " (its source needs RLTSC_TASK_PLUGIN(" + class_name + "), rltsc_sim/task_plugin.h)");
  if (version() != RLTSC_TASK_PLUGIN_API_VERSION)
    at.fail("plugin class " + quote_input(class_name) + " was built against task plugin API " +
            std::to_string(version()) + "; this rltsc_sim has " +
            std::to_string(RLTSC_TASK_PLUGIN_API_VERSION) + ": rebuild it");
  return factory;
}

// command: ctrl (the actuators' own units) or {scale: [...], offset: [...]}.
void read_command_map(const At& root, const Task::ActionMap& actions, TaskInfo& info) {
  if (!root.has("command")) return;
  const At command = root["command"];
  const std::size_t dim = actions.actuators.size();
  if (command.is_text()) {
    if (command.text() != "ctrl") command.fail("is 'ctrl' or {scale: [...], offset: [...]}");
    info.command_scale = actions.scale;
    info.command_offset = actions.offset;
  } else {
    command.only_keys({"scale", "offset"});
    info.command_scale = command.has("scale") ? command["scale"].numbers(dim) : std::vector<double>(dim, 1.0);
    info.command_offset =
        command.has("offset") ? command["offset"].numbers(dim) : std::vector<double>(dim, 0.0);
    for (double scale : info.command_scale) {
      if (scale == 0) command["scale"].fail("a scale of 0 makes every action the same command");
    }
  }
  std::ostringstream text;
  text << "commands (robot units): offset + scale * action:";
  for (std::size_t k = 0; k < dim; ++k)
    text << " [" << info.command_offset[k] << " + " << info.command_scale[k] << " a]";
  info.summary += text.str() + "\n";
}

// A value of the randomize block as set_randomization_key takes it: a
// scalar's text, a list's items joined by spaces.
std::string key_value(const At& value) {
  if (value.is_text()) return value.text();
  if (value.is_list()) {
    std::string joined;
    for (std::size_t k = 0; k < value.size(); ++k) joined += (k ? " " : "") + value.item(k).text();
    return joined;
  }
  value.fail("is a number, a name or a list of numbers");
}

// randomize: {seed, visual: {level, strength, <ranges>, groups: {NAME: {materials, geoms, distinct}}},
// physics: {mass, friction, damping, gain, gravity_jitter, latency, observation_noise}}
void read_randomization(const At& block, mjModel* model, TaskInfo& info) {
  if (!block.is_map()) block.fail("is a map (seed:, visual:, physics:)");
  block.only_keys({"seed", "visual", "physics"});
  Randomization& r = info.randomize;
  auto set = [&](const At& value, const std::string& key) {
    try {
      set_randomization_key(r, key, key_value(value));
    } catch (const std::invalid_argument& error) {
      value.fail(error.what());
    }
  };
  if (block.has("seed")) set(block["seed"], "seed");
  for (const char* part : {"visual", "physics"}) {
    if (!block.has(part)) continue;
    const At section = block[part];
    if (!section.is_map()) section.fail("is a map of randomisation keys");
    for (const auto& entry : section.node()) {
      const std::string name = entry.first.as<std::string>();
      if (std::string(part) == "visual" && name == "groups") continue;
      set(section[name.c_str()], std::string(part) + "." + name);
    }
  }
  if (block.has("visual") && block["visual"].has("groups")) {
    const At groups = block["visual"]["groups"];
    if (!groups.is_map())
      groups.fail("is a map of group names to {materials: [...], geoms: [...], distinct: BOOL}");
    for (const auto& entry : groups.node()) {
      const std::string name = entry.first.as<std::string>();
      const At group = groups[name.c_str()];
      if (!group.is_map()) group.fail("is {materials: [...], geoms: [...], distinct: BOOL}");
      group.only_keys({"materials", "geoms", "distinct"});
      ColorGroup spec;
      spec.name = name;
      if (group.has("materials")) spec.materials = group["materials"].texts();
      if (group.has("geoms")) spec.geoms = group["geoms"].texts();
      if (group.has("distinct")) spec.distinct = group["distinct"].boolean();
      r.visual.groups.push_back(spec);
    }
  }
  try {
    validate_randomization(r);
    // The groups against the model now, not at the first reset. The camera
    // level resolves them without reducing the model's textures (the digest
    // reads the model next).
    VisualRandomization check = r.visual;
    check.level = "camera";
    VisualRandomizer(model, check, r.seed);
  } catch (const std::invalid_argument& error) {
    block.fail(error.what());
  }
}

}  // namespace

bool is_task_file(const std::string& name_or_file) {
  auto ends_with = [&](const std::string& suffix) {
    return name_or_file.size() >= suffix.size() &&
           name_or_file.compare(name_or_file.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  return ends_with(".yaml") || ends_with(".yml");
}

std::string task_file_digest(const std::string& yaml_text, const mjModel* model) {
  // The parsed YAML and the compiled model: comments and layout do not
  // count, every value, name and asset (meshes, textures) does.
  const std::uint64_t hash = fnv1a(YAML::Dump(YAML::Load(yaml_text)), 0xcbf29ce484222325ULL);
  const std::vector<std::uint8_t> bytes = model_bytes(model);
  return digest_text(fnv1a(std::string(bytes.begin(), bytes.end()), hash));
}

TaskInfo load_task_text(const std::string& yaml_text, const std::string& file_label,
                        const std::string& base_dir, const std::string& model_path) {
  YAML::Node root_node;
  try {
    root_node = YAML::Load(yaml_text);
  } catch (const YAML::Exception& error) {
    // yaml-cpp's mark is 0-based; its message repeats it, so say it once.
    throw TaskFileError("task file " + task_file::file_label(file_label) + ", line " +
                        std::to_string(error.mark.line + 1) + ", column " +
                        std::to_string(error.mark.column + 1) + ": not valid YAML: " + error.msg);
  }
  const At root(root_node, "", &file_label);
  if (!root.is_map()) root.fail("a task file is a map (name:, model:, observation:, reward:, ...)");
  root.only_keys({"name", "description", "model", "control_timestep", "substeps", "action_repeat",
                  "episode_length", "camera", "actuators", "command", "observation", "reward", "termination",
                  "reset", "settle", "success", "plugin", "randomize"});
  TaskInfo info{};
  info.name = root["name"].text();
  // The name becomes run folders and file names.
  if (!std::regex_match(info.name, std::regex("[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}")))
    root["name"].fail(quote_input(info.name) +
                      " is not a name of letters, digits, '_', '.' or '-' (at most 64)");
  info.mjcf_path = model_path.empty() ? resolve_model_path(root["model"], base_dir) : model_path;
  info.mjcf_file = fs::path(info.mjcf_path).filename().string();
  std::unique_ptr<Physics> physics;
  try {
    physics = std::make_unique<Physics>(info.mjcf_path);
  } catch (const std::runtime_error& error) {
    root["model"].fail(error.what());
  }
  const double timestep = physics->model()->opt.timestep;
  if (root.has("substeps")) info.substeps = root["substeps"].integer(1, kMaxSubsteps);
  if (root.has("control_timestep")) {
    info.control_timestep = root["control_timestep"].number();
    if (!(info.control_timestep > 0)) root["control_timestep"].fail("must be > 0 seconds");
    const double ratio = info.control_timestep / timestep;
    const long rounded = std::lround(ratio);
    if (rounded < 1 || rounded > kMaxSubsteps || std::abs(ratio - rounded) > 1e-6 * ratio)
      root["control_timestep"].fail(std::to_string(info.control_timestep) + " s is not a whole number (1.." +
                                    std::to_string(kMaxSubsteps) + ") of the model's timestep " +
                                    std::to_string(timestep) + " s");
    if (info.substeps > 0 && info.substeps != rounded)
      root["substeps"].fail(std::to_string(info.substeps) + " substeps of " + std::to_string(timestep) +
                            " s do not make the control timestep " + std::to_string(info.control_timestep) +
                            " s");
  } else if (info.substeps > 0) {
    info.control_timestep = info.substeps * timestep;
  } else {
    root.fail("needs control_timestep (seconds) or substeps (physics steps per control step)");
  }
  info.default_action_repeat = root.has("action_repeat") ? root["action_repeat"].integer(1, 1000) : 1;
  info.episode_control_steps =
      root.has("episode_length") ? root["episode_length"].integer(1, kMaxEpisodeControlSteps) : 1000;
  if (root.has("camera")) {
    const At camera = root["camera"];
    const At name = camera.is_map() ? camera["name"] : camera;
    if (camera.is_map()) camera.only_keys({"name", "width", "height"});
    info.camera = name.text();
    task_file::find_named(name, *physics, mjOBJ_CAMERA, "camera", info.camera);
    if (camera.is_map() && camera.has("width")) info.image_width = camera["width"].integer(1, 4096);
    if (camera.is_map() && camera.has("height")) info.image_height = camera["height"].integer(1, 4096);
  }
  std::unique_ptr<Task> task;
  if (root.has("plugin")) {
    for (const char* own : {"observation", "reward", "termination", "reset", "settle", "actuators"}) {
      if (root.has(own))
        root[own].fail("a plugin task's " + std::string(own) + " is its class's own: remove this key");
    }
    const PluginFactory factory = load_plugin(root["plugin"], base_dir);
    info.make = [factory](const Physics& model) { return std::unique_ptr<Task>(factory(model)); };
    try {
      task = info.make(*physics);
    } catch (const std::exception& error) {
      root["plugin"].fail(std::string("the class's constructor failed: ") + error.what());
    }
    info.summary =
        "plugin: " + root["plugin"].text() + " (reset, reward, observation and termination are its own)\n";
  } else {
    task = task_file::build_file_task(root, *physics, &info.summary);
    // Each Environment reads the file again into a task of its own (yaml-cpp
    // nodes are not safe to share between threads).
    info.make = [yaml_text, file_label](const Physics& model) {
      const std::string label = file_label;
      const At again(YAML::Load(yaml_text), "", &label);
      return task_file::build_file_task(again, model);
    };
  }
  info.state_dim = static_cast<int>(task->state_observation(*physics).size());
  read_command_map(root, task->action_map(*physics), info);
  if (root.has("success")) {
    const At success = root["success"];
    success.only_keys({"return_at_least"});
    info.success_return = success["return_at_least"].number();
    info.summary += "success: an episode's return of at least " + std::to_string(info.success_return) + "\n";
  }
  if (root.has("randomize")) read_randomization(root["randomize"], physics->model(), info);
  info.file = file_label;
  info.file_text = yaml_text;
  info.digest = task_file_digest(yaml_text, physics->model());
  return info;
}

std::vector<std::uint8_t> compiled_model(const TaskInfo& info) {
  const Physics physics(info.mjcf_path);
  return model_bytes(physics.model());
}

UrdfConversion from_urdf(const std::string& urdf, const std::string& mjcf_out) {
  std::error_code exists_error;
  if (!fs::is_regular_file(urdf, exists_error))
    throw std::runtime_error("URDF file '" + urdf + "' does not exist");
  char error[1000] = "";
  mjModel* model = mj_loadXML(urdf.c_str(), nullptr, error, sizeof(error));
  if (!model) throw std::runtime_error("MuJoCo cannot load '" + urdf + "': " + error);
  const UrdfConversion found{model->nbody, model->njnt, model->ngeom, model->nu, model->ncam};
  const int saved = mj_saveLastXML(mjcf_out.c_str(), model, error, sizeof(error));
  mj_deleteModel(model);
  if (!saved) throw std::runtime_error("MuJoCo cannot write '" + mjcf_out + "': " + error);
  return found;
}

TaskInfo load_task_file(const std::string& path) {
  const std::string text = read_whole_file(path, kMaxTaskFileBytes, "task file");
  return load_task_text(text, path, fs::path(path).parent_path().string());
}

TaskInfo resolve_task(const std::string& name_or_file) {
  if (is_task_file(name_or_file)) return load_task_file(name_or_file);
  return find_task(name_or_file);
}

std::string describe_task(const TaskInfo& info) {
  std::ostringstream out;
  out << "task " << info.name << (info.file.empty() ? " (registered)" : " from " + info.file) << "\n"
      << "model: " << (info.mjcf_path.empty() ? info.mjcf_file : info.mjcf_path) << "\n"
      << "control timestep: " << info.control_timestep << " s";
  if (info.substeps > 0) out << " (" << info.substeps << " substeps)";
  out << "\naction repeat: " << info.default_action_repeat << "\nepisode: " << info.episode_control_steps
      << " control steps (" << info.episode_control_steps * info.control_timestep << " s)\n"
      << "camera: " << (info.camera.empty() ? "the config's" : info.camera);
  if (info.image_width > 0) out << ", " << info.image_width << "x" << info.image_height;
  out << "\nstate observation: " << info.state_dim << " values\n";
  if (!info.digest.empty()) out << "digest: " << info.digest << "\n";
  out << info.summary;
  return out.str();
}

}  // namespace rltsc_sim
