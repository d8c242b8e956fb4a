#include "rltsc_agent/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "rltsc_agent/conv_weight_grad.h"
#include "rltsc_agent/fused_conv.h"
#include "rltsc_sim/quote_input.h"
#include "rltsc_sim/randomization.h"
#include "rltsc_sim/share_dir.h"
#include "rltsc_sim/task.h"
#include "rltsc_sim/task_file.h"

namespace rltsc_agent {
namespace {

struct Field {
  std::function<void(ResolvedConfig&, const std::string&)> set;
  std::function<std::string(const ResolvedConfig&)> get;
};

// The spellings of a boolean setting (YAML's and the command line's).
std::optional<bool> bool_from_text(const std::string& text) {
  if (text == "true" || text == "True" || text == "1") return true;
  if (text == "false" || text == "False" || text == "0") return false;
  return std::nullopt;
}

template <typename T>
T parse_value(const std::string& key, const std::string& text) {
  if constexpr (std::is_same_v<T, std::string>) {
    return text;
  } else if constexpr (std::is_same_v<T, bool>) {
    if (const auto value = bool_from_text(text)) return *value;
    throw std::invalid_argument("config key '" + key + "': '" + text + "' is not a boolean");
  } else {
    std::istringstream in(text);
    T value;
    in >> value;
    if (in.fail() || !in.eof()) {
      throw std::invalid_argument("config key '" + key + "': '" + text + "' is not a number");
    }
    return value;
  }
}

template <typename T>
std::string format_value(const T& value) {
  if constexpr (std::is_same_v<T, std::string>) {
    return value.empty() ? "\"\"" : value;  // a bare "key:" would read back as null
  } else if constexpr (std::is_same_v<T, bool>) {
    return value ? "true" : "false";
  } else {
    std::ostringstream out;
    out.precision(10);
    out << value;
    return out.str();
  }
}

template <typename T, typename Section>
Field field(Section ResolvedConfig::*section, T Section::*member, const std::string& key) {
  return {
      [=](ResolvedConfig& c, const std::string& text) { (c.*section).*member = parse_value<T>(key, text); },
      [=](const ResolvedConfig& c) { return format_value((c.*section).*member); }};
}

const std::vector<std::pair<std::string, Field>>& fields() {
  using A = AgentConfig;
  using T = TrainConfig;
  AgentConfig ResolvedConfig::*const a = &ResolvedConfig::agent;
  TrainConfig ResolvedConfig::*const t = &ResolvedConfig::train;
  static const std::vector<std::pair<std::string, Field>> table = {
      {"mode", field(a, &A::mode, "mode")},
      {"residual_blocks", field(a, &A::residual_blocks, "residual_blocks")},
      {"feature_dim", field(a, &A::feature_dim, "feature_dim")},
      {"hidden_dim", field(a, &A::hidden_dim, "hidden_dim")},
      {"projection_dim", field(a, &A::projection_dim, "projection_dim")},
      {"projection_hidden", field(a, &A::projection_hidden, "projection_hidden")},
      {"batch_size", field(a, &A::batch_size, "batch_size")},
      {"replay_capacity", field(a, &A::replay_capacity, "replay_capacity")},
      {"frame_stack", field(a, &A::frame_stack, "frame_stack")},
      {"gamma", field(a, &A::gamma, "gamma")},
      {"critic_lr", field(a, &A::critic_lr, "critic_lr")},
      {"actor_lr", field(a, &A::actor_lr, "actor_lr")},
      {"contrastive_lr", field(a, &A::contrastive_lr, "contrastive_lr")},
      {"alpha_lr", field(a, &A::alpha_lr, "alpha_lr")},
      {"alpha_beta1", field(a, &A::alpha_beta1, "alpha_beta1")},
      {"init_temperature", field(a, &A::init_temperature, "init_temperature")},
      {"critic_tau", field(a, &A::critic_tau, "critic_tau")},
      {"encoder_momentum", field(a, &A::encoder_momentum, "encoder_momentum")},
      {"actor_update_every", field(a, &A::actor_update_every, "actor_update_every")},
      {"target_update_every", field(a, &A::target_update_every, "target_update_every")},
      {"updates_per_step", field(a, &A::updates_per_step, "updates_per_step")},
      {"init_random_steps", field(a, &A::init_random_steps, "init_random_steps")},
      {"log_std_min", field(a, &A::log_std_min, "log_std_min")},
      {"log_std_max", field(a, &A::log_std_max, "log_std_max")},
      {"tsc.teacher_grad", field(a, &A::tsc_teacher_grad, "tsc.teacher_grad")},
      {"tsc.target_encoders", field(a, &A::tsc_target_encoders, "tsc.target_encoders")},
      {"aug.subpixel", field(a, &A::aug_subpixel, "aug.subpixel")},
      {"aug.pad", field(a, &A::aug_pad, "aug.pad")},
      {"actor_head", field(a, &A::actor_head, "actor_head")},
      {"contrastive_step", field(a, &A::contrastive_step, "contrastive_step")},
      {"update_order", field(a, &A::update_order, "update_order")},
      {"log_prob_squash", field(a, &A::log_prob_squash, "log_prob_squash")},
      {"encoder_chunk", field(a, &A::encoder_chunk, "encoder_chunk")},
      {"bf16", field(a, &A::bf16, "bf16")},
      {"channels_last", field(a, &A::channels_last, "channels_last")},
      {"bf16_mlp", field(a, &A::bf16_mlp, "bf16_mlp")},
      {"fused_conv", field(a, &A::fused_conv, "fused_conv")},
      {"conv_weight_grad", field(a, &A::conv_weight_grad, "conv_weight_grad")},
      {"device", field(a, &A::device, "device")},
      {"threads", field(a, &A::threads, "threads")},
      {"blas_threads", field(a, &A::blas_threads, "blas_threads")},
      {"task", field(t, &T::task, "task")},
      {"task_digest", field(t, &T::task_digest, "task_digest")},
      {"command_scale", field(t, &T::command_scale, "command_scale")},
      {"command_offset", field(t, &T::command_offset, "command_offset")},
      {"action_repeat", field(t, &T::action_repeat, "action_repeat")},
      {"env_steps", field(t, &T::env_steps, "env_steps")},
      {"eval_every", field(t, &T::eval_every, "eval_every")},
      {"eval_episodes", field(t, &T::eval_episodes, "eval_episodes")},
      {"checkpoint_every", field(t, &T::checkpoint_every, "checkpoint_every")},
      {"seed", field(t, &T::seed, "seed")},
      {"output_dir", field(t, &T::output_dir, "output_dir")},
      {"log_every", field(t, &T::log_every, "log_every")},
      {"resume", field(t, &T::resume, "resume")},
      {"eval_levels", field(t, &T::eval_levels, "eval_levels")},
  };
  return table;
}

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("config: " + what);
}

void flatten(const YAML::Node& node, const std::string& prefix,
             std::vector<std::pair<std::string, std::string>>& out, const std::string& path) {
  for (const auto& item : node) {
    const std::string key = prefix + item.first.as<std::string>();
    if (item.second.IsMap()) {
      flatten(item.second, key + ".", out, path);
    } else if (item.second.IsNull()) {
      out.emplace_back(key, "");  // "key:" with no value: empty
    } else if (item.second.IsScalar()) {
      out.emplace_back(key, item.second.as<std::string>());
    } else {
      throw std::runtime_error(path + ": key '" + key + "' must be a scalar or a map");
    }
  }
}

}  // namespace

std::vector<std::string> config_keys() {
  std::vector<std::string> keys;
  for (const auto& entry : fields()) keys.push_back(entry.first);
  return keys;
}

namespace {

// auto | a boolean (validate() refuses anything else).
bool is_switch(const std::string& value) { return value == "auto" || bool_from_text(value).has_value(); }

bool resolve_switch(const std::string& value, bool automatic) {
  return value == "auto" ? automatic : bool_from_text(value).value_or(false);
}

// The CPU's flags line of /proc/cpuinfo, with a space at each end.
const std::string& cpu_flags() {
  static const std::string flags = [] {
    std::ifstream cpuinfo("/proc/cpuinfo");
    for (std::string line; std::getline(cpuinfo, line);) {
      if (line.rfind("flags", 0) == 0) return ' ' + line + ' ';
    }
    return std::string();
  }();
  return flags;
}

bool cpu_has_flag(const std::string& flag) { return cpu_flags().find(' ' + flag + ' ') != std::string::npos; }

}  // namespace

bool cpu_has_native_bf16() { return cpu_has_flag("avx512_bf16") || cpu_has_flag("amx_bf16"); }

bool cpu_has_amx_bf16() { return cpu_has_flag("amx_bf16"); }

bool AgentConfig::use_bf16() const { return resolve_switch(bf16, device == "cpu" && cpu_has_native_bf16()); }

bool AgentConfig::use_channels_last() const { return resolve_switch(channels_last, use_bf16()); }

// auto leaves sac_state, the fp32 reference, in fp32.
bool AgentConfig::use_bf16_mlp() const {
  return device == "cpu" && resolve_switch(bf16_mlp, pixels() && use_bf16());
}

bool AgentConfig::use_fused_conv() const {
  return resolve_switch(fused_conv, fused_conv_built() && use_bf16() && use_channels_last());
}

bool AgentConfig::use_conv_weight_grad() const {
  return use_fused_conv() &&
         resolve_switch(conv_weight_grad, conv_weight_grad_runs_here() && !cpu_has_amx_bf16());
}

std::string encoder_precision(const AgentConfig& config) {
  std::string text = config.use_bf16() ? "bf16 autocast" : "fp32";
  text += config.use_channels_last() ? ", channels-last" : ", NCHW";
  text += config.use_bf16_mlp() ? "; MLP hidden layers bf16" : "; MLPs fp32";
  if (config.use_fused_conv()) text += "; ReLU and sums fused into the convolutions";
  if (config.use_conv_weight_grad()) text += "; their weight gradients in the core's loop";
  text += " (bf16=" + config.bf16 + ", channels_last=" + config.channels_last +
          ", bf16_mlp=" + config.bf16_mlp + ", fused_conv=" + config.fused_conv +
          ", conv_weight_grad=" + config.conv_weight_grad + "; this CPU ";
  text += cpu_has_native_bf16() ? "has" : "has no";
  return text + " native bf16)";
}

void AgentConfig::validate_mode() const {
  require(mode == "curl" || mode == "rltsc_no_tsc" || mode == "rltsc" || mode == "sac_state",
          "mode must be curl, rltsc_no_tsc, rltsc or sac_state, not " + rltsc_sim::quote_input(mode));
}

void AgentConfig::validate() const {
  validate_mode();
  require(tsc_target_encoders == "current" || tsc_target_encoders == "ema_copy",
          "tsc.target_encoders must be current or ema_copy");
  require(actor_head == "own" || actor_head == "shared",
          "actor_head must be own or shared, not '" + actor_head + "'");
  require(contrastive_step == "separate" || contrastive_step == "joint",
          "contrastive_step must be separate or joint, not '" + contrastive_step + "'");
  require(update_order == "one_pass" || update_order == "curl",
          "update_order must be one_pass or curl, not '" + update_order + "'");
  require(
      update_order != "curl" || (mode == "curl" && actor_head == "own" && contrastive_step == "separate"),
      "update_order=curl is CURL's update: it needs mode=curl, actor_head=own and contrastive_step=separate");
  require(log_prob_squash == "exact" || log_prob_squash == "curl",
          "log_prob_squash must be exact or curl, not '" + log_prob_squash + "'");
  require(device == "cpu" || device.rfind("cuda", 0) == 0, "device must be cpu or cuda[:N]");
  require(batch_size > 1, "batch_size must be > 1 (InfoNCE needs negatives)");
  require(replay_capacity > batch_size, "replay_capacity must exceed batch_size");
  require(frame_stack >= 1 && residual_blocks >= 0 && feature_dim > 0 && hidden_dim > 0,
          "network sizes must be positive");
  require(gamma >= 0 && gamma <= 1, "gamma must be in [0, 1]");
  require(encoder_momentum >= 0 && encoder_momentum <= 1, "encoder_momentum must be in [0, 1]");
  require(critic_tau >= 0 && critic_tau <= 1, "critic_tau must be in [0, 1]");
  require(actor_update_every >= 1 && target_update_every >= 1 && updates_per_step >= 1,
          "update periods must be >= 1");
  require(init_random_steps >= 0 && aug_pad >= 0 && encoder_chunk >= 0, "counts must be non-negative");
  require(threads >= 1 && blas_threads >= 1, "threads and blas_threads must be >= 1");
  require(is_switch(bf16), "bf16 must be auto, true or false, not '" + bf16 + "'");
  require(is_switch(channels_last), "channels_last must be auto, true or false, not '" + channels_last + "'");
  require(is_switch(bf16_mlp), "bf16_mlp must be auto, true or false, not '" + bf16_mlp + "'");
  require(is_switch(fused_conv), "fused_conv must be auto, true or false, not '" + fused_conv + "'");
  if (fused_conv == "true") {
    require(fused_conv_built(),
            "fused_conv=true: this build has no oneDNN headers (libdnnl-dev); use auto or false");
    require(
        use_bf16() && use_channels_last(),
        "fused_conv=true needs the bf16 channels-last encoders (bf16, channels_last), which this config does "
        "not use");
  }
  require(is_switch(conv_weight_grad),
          "conv_weight_grad must be auto, true or false, not '" + conv_weight_grad + "'");
  if (conv_weight_grad == "true") {
    require(conv_weight_grad_runs_here(),
            "conv_weight_grad=true: this CPU has no AVX512-BF16; use auto or false");
    require(use_fused_conv(),
            "conv_weight_grad=true needs the fused convolutions (fused_conv), which this config "
            "does not use");
  }
  require(log_std_min < log_std_max, "log_std_min must be below log_std_max");
  require(init_temperature > 0, "init_temperature must be positive");
}

void TrainConfig::validate() const {
  require(env_steps > 0 && eval_every > 0 && eval_episodes > 0 && log_every > 0,
          "env_steps, eval_every, eval_episodes and log_every must be positive");
  // Ranges set by one key and checked against another (low above high) fail here.
  try {
    rltsc_sim::with_overrides(rltsc_sim::Randomization{}, randomize);
  } catch (const std::invalid_argument& error) {
    throw std::invalid_argument(std::string("config: ") + error.what());
  }
  auto evaluation = randomize;
  for (const auto& [key, value] : eval_randomize) evaluation[key] = value;
  try {
    rltsc_sim::with_overrides(rltsc_sim::Randomization{}, evaluation);
  } catch (const std::invalid_argument& error) {
    throw std::invalid_argument(std::string("config: eval_") + error.what());
  }
  for (const std::string& level : eval_level_list()) {
    const auto& known = rltsc_sim::visual_levels();
    require(std::find(known.begin(), known.end(), level) != known.end(),
            "eval_levels: unknown level " + rltsc_sim::quote_input(level));
  }
  require(checkpoint_every >= 0 && action_repeat >= 0, "checkpoint_every/action_repeat must be >= 0");
  require(!output_dir.empty(), "output_dir must be set");
}

namespace {

// randomize.KEY and eval_randomize.KEY: checked by rltsc_sim as they are set,
// so that a typo or a bad range is refused here, naming the key.
bool apply_randomization_setting(ResolvedConfig& config, const std::string& key, const std::string& value) {
  for (const auto& [prefix, keys] :
       {std::pair<std::string, std::map<std::string, std::string>*>{"randomize.", &config.train.randomize},
        {"eval_randomize.", &config.train.eval_randomize}}) {
    if (key.rfind(prefix, 0) != 0) continue;
    const std::string name = key.substr(prefix.size());
    rltsc_sim::Randomization scratch;
    try {
      rltsc_sim::set_randomization_key(scratch, name, value);
    } catch (const std::invalid_argument& error) {
      const std::string message = error.what();
      throw std::invalid_argument("config key '" + key +
                                  "': " + (prefix == "randomize." ? message : "eval_" + message));
    }
    (*keys)[name] = value;
    return true;
  }
  return false;
}

}  // namespace

void apply_setting(ResolvedConfig& config, const std::string& key, const std::string& value) {
  if (apply_randomization_setting(config, key, value)) return;
  for (const auto& [name, f] : fields()) {
    if (name == key) {
      f.set(config, value);
      return;
    }
  }
  throw std::invalid_argument("unknown config key '" + key + "'");
}

void apply_yaml_file(ResolvedConfig& config, const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw std::runtime_error("config file '" + path + "' cannot be read");
  } catch (const YAML::Exception& error) {
    throw std::runtime_error("config file '" + path + "' is not valid YAML: " + error.what());
  }
  if (root.IsNull()) return;
  if (!root.IsMap()) throw std::runtime_error("config file '" + path + "' must be a map");
  std::vector<std::pair<std::string, std::string>> settings;
  flatten(root, "", settings, path);
  for (const auto& [key, value] : settings) {
    try {
      apply_setting(config, key, value);
    } catch (const std::invalid_argument& error) {
      throw std::runtime_error(path + ": " + error.what());
    }
  }
}

std::string default_config_dir() {
  static const std::string dir = rltsc_sim::find_share_dir("rltsc_agent", "config", "RLTSC_CONFIG_DIR");
  return dir;
}

ResolvedConfig resolve_config(const std::string& config_dir, const std::vector<std::string>& overrides) {
  std::vector<std::pair<std::string, std::string>> parsed;
  for (const std::string& text : overrides) {
    const auto eq = text.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw std::invalid_argument("override '" + text + "' is not key=value");
    }
    parsed.emplace_back(text.substr(0, eq), text.substr(eq + 1));
  }
  for (const auto& [key, value] : parsed) {
    if (key == "resume" && !value.empty()) return checkpoint_run(value, overrides).config;
  }
  ResolvedConfig config;
  apply_yaml_file(config, config_dir + "/defaults.yaml");
  for (const auto& [key, value] : parsed) {
    if (key == "task") config.train.task = value;
    if (key == "mode") config.agent.mode = value;
  }
  // Both names become file names below: only known ones (a mode of "." or
  // "../x" read other files; found by fuzz_config). A task file is loaded
  // and checked here, before anything runs; its name is a plain word.
  const rltsc_sim::TaskInfo task = rltsc_sim::resolve_task(config.train.task);
  config.agent.validate_mode();
  const std::string mode_file = config_dir + "/modes/" + config.agent.mode + ".yaml";
  if (std::filesystem::exists(mode_file)) apply_yaml_file(config, mode_file);
  const std::string task_file = config_dir + "/tasks/" + task.name + ".yaml";
  if (std::filesystem::exists(task_file)) apply_yaml_file(config, task_file);
  for (const auto& [key, value] : parsed) apply_setting(config, key, value);
  config.agent.validate();
  config.train.validate();
  // The task's own action repeat lives in its definition; the config records
  // the value in force, so that logs and checkpoints say it.
  if (config.train.action_repeat == 0) {
    config.train.action_repeat = task.default_action_repeat;
  }
  if (!task.file.empty())
    config.train.task = std::filesystem::absolute(task.file).lexically_normal().string();
  config.train.task_digest = task.digest;
  if (config.train.command_scale.empty()) config.train.command_scale = numbers_to_text(task.command_scale);
  if (config.train.command_offset.empty()) config.train.command_offset = numbers_to_text(task.command_offset);
  return config;
}

std::vector<double> numbers_from_text(const std::string& text, const std::string& what) {
  std::vector<double> values;
  std::istringstream in(text);
  for (std::string token; in >> token;) {
    std::size_t used = 0;
    double value = NAN;
    try {
      value = std::stod(token, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != token.size() || !std::isfinite(value))
      throw std::invalid_argument(what + ": '" + token + "' is not a finite number");
    values.push_back(value);
  }
  return values;
}

std::string numbers_to_text(const std::vector<double>& values) {
  std::ostringstream out;
  out.precision(17);
  for (std::size_t i = 0; i < values.size(); ++i) out << (i ? " " : "") << values[i];
  return out.str();
}

std::string task_name(const std::string& task) {
  return rltsc_sim::is_task_file(task) ? rltsc_sim::load_task_file(task).name : task;
}

namespace {

// A checkpoint of a task file is only good for that file as it was.
void check_task_file_unchanged(const TrainConfig& train, const std::string& checkpoint) {
  if (!rltsc_sim::is_task_file(train.task)) return;
  rltsc_sim::TaskInfo now;
  try {
    now = rltsc_sim::load_task_file(train.task);
  } catch (const std::invalid_argument& error) {
    throw std::runtime_error("checkpoint '" + checkpoint + "' was trained on task file '" + train.task +
                             "', which no longer loads: " + error.what());
  }
  if (!train.task_digest.empty() && now.digest != train.task_digest) {
    throw std::runtime_error("checkpoint '" + checkpoint + "' was trained on task file '" + train.task +
                             "' with digest " + train.task_digest +
                             "; the file, its MJCF or an asset has changed " + "since (digest now " +
                             now.digest + "), so its policy is not for this task. Restore " +
                             "the file (the run folder keeps its text as task.yaml) or train anew");
  }
}

}  // namespace

std::vector<std::pair<std::string, std::string>> legacy_defaults() {
  return {{"actor_head", "shared"},    {"contrastive_step", "joint"}, {"bf16_mlp", "false"},
          {"fused_conv", "false"},     {"conv_weight_grad", "false"}, {"update_order", "one_pass"},
          {"log_prob_squash", "exact"}};
}

std::string to_yaml(const ResolvedConfig& config) {
  std::string out;
  for (const auto& [name, f] : fields()) out += name + ": " + f.get(config) + "\n";
  // Only the keys set: a run without randomisation writes what it wrote before.
  for (const auto& [key, value] : config.train.randomize) out += "randomize." + key + ": \"" + value + "\"\n";
  for (const auto& [key, value] : config.train.eval_randomize)
    out += "eval_randomize." + key + ": \"" + value + "\"\n";
  return out;
}

std::vector<std::string> TrainConfig::eval_level_list() const {
  std::string text = eval_levels;  // "none color_hard" or "none,color_hard" (run lists split on spaces)
  std::replace(text.begin(), text.end(), ',', ' ');
  std::istringstream in(text);
  std::vector<std::string> levels;
  for (std::string level; in >> level;) levels.push_back(level);
  return levels;
}

CheckpointRun checkpoint_run(const std::string& checkpoint, const std::vector<std::string>& settings) {
  namespace fs = std::filesystem;
  if (checkpoint.empty()) throw std::invalid_argument("no checkpoint given");
  if (!fs::exists(checkpoint)) throw std::runtime_error("checkpoint '" + checkpoint + "' does not exist");
  const fs::path learner =
      fs::is_directory(checkpoint) ? fs::path(checkpoint) / "learner.pt" : fs::path(checkpoint);
  if (!fs::exists(learner)) throw std::runtime_error("checkpoint '" + checkpoint + "' has no learner.pt");
  fs::path yaml;
  for (const fs::path& dir : {learner.parent_path(), learner.parent_path().parent_path()}) {
    if (fs::exists(dir / "config.yaml")) {
      yaml = dir / "config.yaml";
      break;
    }
  }
  if (yaml.empty()) throw std::runtime_error("no config.yaml beside or above '" + learner.string() + "'");
  CheckpointRun run;
  for (const auto& [key, value] : legacy_defaults()) apply_setting(run.config, key, value);
  apply_yaml_file(run.config, yaml.string());
  for (const std::string& setting : settings) {
    const auto eq = setting.find('=');
    if (eq == std::string::npos) throw std::invalid_argument("setting '" + setting + "' is not key=value");
    apply_setting(run.config, setting.substr(0, eq), setting.substr(eq + 1));
  }
  run.config.agent.validate();
  run.config.train.validate();
  check_task_file_unchanged(run.config.train, checkpoint);
  run.learner_path = learner.string();
  return run;
}

}  // namespace rltsc_agent
