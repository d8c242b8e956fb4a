#include "rltsc_agent/trainer.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>

namespace rltsc_agent {
namespace {

using Clock = std::chrono::steady_clock;

rltsc_sim::EnvironmentConfig env_config(const ResolvedConfig& c) {
  rltsc_sim::EnvironmentConfig e;
  e.task = c.train.task;
  e.action_repeat = c.train.action_repeat;
  e.frame_stack = c.agent.frame_stack;
  e.render = c.agent.pixels();
  return e;
}

EvalResult summarize(std::vector<double> returns) {
  EvalResult r;
  for (double x : returns) r.mean += x / returns.size();
  for (double x : returns) r.std += (x - r.mean) * (x - r.mean) / returns.size();
  r.std = std::sqrt(r.std);
  r.returns = std::move(returns);
  return r;
}

ObservationSpec observation_spec(const rltsc_sim::EnvironmentSpec& spec) {
  ObservationSpec obs;
  obs.action_dim = spec.action_dim;
  obs.state_dim = spec.state_dim;
  obs.channels = 3 * spec.frame_stack;
  obs.height = spec.image_height;
  obs.width = spec.image_width;
  return obs;
}

std::unique_ptr<ReplayBuffer> make_buffer(const ResolvedConfig& c, const rltsc_sim::EnvironmentSpec& spec) {
  std::vector<int64_t> frame_shape;
  if (c.agent.pixels()) frame_shape = {3, spec.image_height, spec.image_width};
  return std::make_unique<ReplayBuffer>(c.agent.replay_capacity, frame_shape, spec.state_dim,
                                        spec.action_dim, spec.frame_stack);
}

constexpr char kStateMagic[8] = {'R', 'L', 'T', 'S', 'C', 'T', 'R', '1'};

template <typename T>
void put(std::ostream& out, const T& value) {
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

template <typename T>
T take(std::istream& in, const std::string& path) {
  T value{};
  in.read(reinterpret_cast<char*>(&value), sizeof(T));
  if (!in) throw std::runtime_error("trainer state '" + path + "' is truncated");
  return value;
}

void put_string(std::ostream& out, const std::string& text) {
  put<std::uint64_t>(out, text.size());
  out.write(text.data(), text.size());
}

std::string take_string(std::istream& in, const std::string& path) {
  const auto size = take<std::uint64_t>(in, path);
  if (size > (1ULL << 24)) throw std::runtime_error("trainer state '" + path + "' is corrupt");
  std::string text(size, '\0');
  in.read(text.data(), size);
  if (!in) throw std::runtime_error("trainer state '" + path + "' is truncated");
  return text;
}

void put_doubles(std::ostream& out, const std::vector<double>& values) {
  put<std::uint64_t>(out, values.size());
  for (double v : values) put(out, v);
}

std::vector<double> take_doubles(std::istream& in, const std::string& path) {
  const auto size = take<std::uint64_t>(in, path);
  if (size > (1ULL << 20)) throw std::runtime_error("trainer state '" + path + "' is corrupt");
  std::vector<double> values(size);
  for (double& v : values) v = take<double>(in, path);
  return values;
}

std::uintmax_t file_size_or_zero(const std::string& path) {
  std::error_code error;
  const auto size = std::filesystem::file_size(path, error);
  return error ? 0 : size;
}

std::string format_duration(double seconds) {
  char text[32];
  const long s = static_cast<long>(seconds);
  std::snprintf(text, sizeof(text), "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return text;
}

}  // namespace

Trainer::Trainer(const ResolvedConfig& config) : config_(config), rng_(config.train.seed) {
  torch::set_num_threads(config_.agent.threads);
  env_ = std::make_unique<rltsc_sim::Environment>(env_config(config_));
  eval_env_ = std::make_unique<rltsc_sim::Environment>(env_config(config_));
  learner_ = std::make_unique<Learner>(config_.agent, observation_spec(env_->spec()), config_.train.seed);
  buffer_ = make_buffer(config_, env_->spec());
}

torch::Tensor Trainer::observation(const rltsc_sim::Environment& env,
                                   const rltsc_sim::TimeStep& step) const {
  if (!config_.agent.pixels()) {
    return torch::tensor(std::vector<float>(step.state.begin(), step.state.end()));
  }
  // H x W x (3 * stack), oldest frame first -> (3 * stack) x H x W.
  std::vector<std::uint8_t> pixels = env.stacked_pixels();
  const auto& spec = env.spec();
  return torch::from_blob(pixels.data(), {spec.image_height, spec.image_width, 3 * spec.frame_stack},
                          torch::kUInt8)
      .permute({2, 0, 1})
      .clone();
}

std::vector<double> Trainer::choose_action(const rltsc_sim::TimeStep& step) {
  const int dim = env_->spec().action_dim;
  std::vector<double> action(dim);
  if (agent_steps_ < config_.agent.init_random_steps) {
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    for (double& a : action) a = uniform(rng_);
    return action;
  }
  const std::vector<float> chosen = learner_->act(observation(*env_, step), false);
  std::copy(chosen.begin(), chosen.end(), action.begin());
  return action;
}

void Trainer::record_first(const rltsc_sim::TimeStep& step) {
  buffer_->add_first(step.frame.empty() ? nullptr : step.frame.rgb.data(), step.state);
}

EvalResult Trainer::evaluate() {
  std::vector<double> returns;
  for (int e = 0; e < config_.train.eval_episodes; ++e) {
    // Evaluation episodes have their own seeds, apart from training's.
    rltsc_sim::TimeStep step = eval_env_->reset(1000003ULL * (config_.train.seed + 1) + 1000 * eval_index_ + e);
    double total = 0;
    while (!step.last()) {
      const std::vector<float> a = learner_->act(observation(*eval_env_, step), true);
      step = eval_env_->step(std::vector<double>(a.begin(), a.end()));
      total += step.reward;
    }
    returns.push_back(total);
  }
  ++eval_index_;
  return summarize(returns);
}

void Trainer::log_progress(double seconds) {
  const double done = static_cast<double>(env_steps_) / config_.train.env_steps;
  const double eta = done > 0 ? seconds * (1 - done) / done : 0;
  std::printf("[%s %s] env %ld/%ld (%.0f%%) | episode %d return %.1f | eval %.1f +- %.1f | "
              "critic %.4f | alpha %.4f | %.2f updates/s | elapsed %s ETA %s\n",
              config_.agent.mode.c_str(), config_.train.task.c_str(), env_steps_,
              config_.train.env_steps, 100 * done, episode_, last_return_, last_eval_.mean,
              last_eval_.std, last_metrics_.critic_loss, last_metrics_.alpha, updates_per_second(),
              format_duration(seconds).c_str(), format_duration(eta).c_str());
  std::fflush(stdout);
}

void Trainer::run_evaluation() {
  last_eval_ = evaluate();
  eval_csv_ << env_steps_ << ',' << last_eval_.mean << ',' << last_eval_.std << ','
            << last_eval_.returns.size() << '\n' << std::flush;
  next_eval_ = env_steps_ + config_.train.eval_every;
}

void Trainer::agent_step() {
  const std::vector<double> action = choose_action(step_);
  if (agent_steps_ >= config_.agent.init_random_steps) {
    const auto update_start = Clock::now();
    for (int u = 0; u < config_.agent.updates_per_step; ++u) {
      last_metrics_ = learner_->update(buffer_->sample(config_.agent.batch_size, rng_));
      ++updates_;
    }
    // Throughput of the updates themselves, not diluted by acting and evaluation.
    update_seconds_ += std::chrono::duration<double>(Clock::now() - update_start).count();
  }
  step_ = env_->step(action);
  buffer_->add_step(action, step_.reward, step_.discount,
                    step_.frame.empty() ? nullptr : step_.frame.rgb.data(), step_.state);
  episode_return_ += step_.reward;
  ++agent_steps_;
  env_steps_ += env_->spec().action_repeat;
  if (!step_.last()) return;
  last_return_ = episode_return_;
  train_csv_ << env_steps_ << ',' << episode_ << ',' << episode_return_ << ','
             << last_metrics_.critic_loss << ',' << last_metrics_.contrastive_loss << ','
             << last_metrics_.actor_loss << ',' << last_metrics_.alpha << ','
             << updates_per_second() << '\n' << std::flush;
  ++episode_;
  episode_return_ = 0;
  step_ = env_->reset();
  record_first(step_);
}

EvalResult Trainer::run() {
  const std::string& dir = config_.train.output_dir;
  std::filesystem::create_directories(dir);
  const bool resuming = !config_.train.resume.empty();
  if (resuming) {
    load_checkpoint(config_.train.resume);
  } else {
    std::ofstream(dir + "/train.csv") << "env_steps,episode,episode_return,critic_loss,"
                                         "contrastive_loss,actor_loss,alpha,updates_per_s\n";
    std::ofstream(dir + "/eval.csv") << "env_steps,eval_mean,eval_std,episodes\n";
  }
  std::ofstream(dir + "/config.yaml") << to_yaml(config_);
  train_csv_.open(dir + "/train.csv", std::ios::app);
  eval_csv_.open(dir + "/eval.csv", std::ios::app);
  if (!train_csv_ || !eval_csv_) throw std::runtime_error("cannot write logs in '" + dir + "'");
  std::printf("resolved config:\n%s", to_yaml(config_).c_str());

  const auto start = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  if (!resuming) {
    step_ = env_->reset(config_.train.seed);
    record_first(step_);
    run_evaluation();
    next_checkpoint_ = config_.train.checkpoint_every;
  }
  long next_log = (env_steps_ / config_.train.log_every + 1) * config_.train.log_every;
  while (env_steps_ < config_.train.env_steps) {
    agent_step();
    if (env_steps_ >= next_eval_) run_evaluation();
    if (config_.train.checkpoint_every > 0 && env_steps_ >= next_checkpoint_ &&
        env_steps_ < config_.train.env_steps) {
      save_checkpoint(dir + "/checkpoint");
      next_checkpoint_ += config_.train.checkpoint_every;
    }
    if (env_steps_ >= next_log) {
      log_progress(elapsed());
      next_log += config_.train.log_every;
    }
  }
  if (next_eval_ != env_steps_ + config_.train.eval_every) run_evaluation();  // off-schedule end
  learner_->save(dir + "/learner.pt");
  save_checkpoint(dir + "/checkpoint");
  log_progress(elapsed());
  return last_eval_;
}

void Trainer::save_checkpoint(const std::string& dir) {
  namespace fs = std::filesystem;
  const std::string tmp = dir + ".tmp", old = dir + ".old";
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  learner_->save(tmp + "/learner.pt");
  buffer_->save(tmp + "/replay.bin");
  {
    std::ofstream out(tmp + "/trainer.state", std::ios::binary);
    out.write(kStateMagic, sizeof(kStateMagic));
    for (long v : {env_steps_, agent_steps_, next_eval_, next_checkpoint_, updates_}) put(out, v);
    put(out, episode_);
    put(out, eval_index_);
    put(out, episode_return_);
    put(out, last_return_);
    put(out, update_seconds_);
    put(out, last_eval_.mean);
    put(out, last_eval_.std);
    put_doubles(out, last_eval_.returns);
    for (double v : {last_metrics_.critic_loss, last_metrics_.contrastive_loss, last_metrics_.actor_loss,
                     last_metrics_.alpha_loss, last_metrics_.alpha, last_metrics_.q_mean}) {
      put(out, v);
    }
    std::ostringstream rng;
    rng << rng_;
    put_string(out, rng.str());
    put_doubles(out, step_.state);
    put<std::uint64_t>(out, file_size_or_zero(config_.train.output_dir + "/train.csv"));
    put<std::uint64_t>(out, file_size_or_zero(config_.train.output_dir + "/eval.csv"));
    rltsc_sim::write_environment_state(out, env_->save_state());
    if (!out) throw std::runtime_error("writing checkpoint '" + tmp + "' failed");
  }
  // Swap folders so that some whole checkpoint exists at every moment.
  fs::remove_all(old);
  if (fs::exists(dir)) fs::rename(dir, old);
  fs::rename(tmp, dir);
  fs::remove_all(old);
}

void Trainer::load_checkpoint(const std::string& dir) {
  const std::string state_path = dir + "/trainer.state";
  std::ifstream in(state_path, std::ios::binary);
  if (!in) throw std::runtime_error("checkpoint '" + dir + "' has no readable trainer.state");
  char magic[8];
  in.read(magic, sizeof(magic));
  if (!in || std::memcmp(magic, kStateMagic, sizeof(magic)) != 0) {
    throw std::runtime_error("'" + state_path + "' is not an RLTSC trainer state");
  }
  // Everything is read into fresh objects first: a bad file changes nothing.
  long counters[5];
  for (long& v : counters) v = take<long>(in, state_path);
  const int episode = take<int>(in, state_path), eval_index = take<int>(in, state_path);
  const double episode_return = take<double>(in, state_path), last_return = take<double>(in, state_path);
  const double update_seconds = take<double>(in, state_path);
  EvalResult eval;
  eval.mean = take<double>(in, state_path);
  eval.std = take<double>(in, state_path);
  eval.returns = take_doubles(in, state_path);
  UpdateMetrics metrics;
  for (double* v : {&metrics.critic_loss, &metrics.contrastive_loss, &metrics.actor_loss,
                    &metrics.alpha_loss, &metrics.alpha, &metrics.q_mean}) {
    *v = take<double>(in, state_path);
  }
  std::mt19937_64 rng;
  std::istringstream(take_string(in, state_path)) >> rng;
  const std::vector<double> state = take_doubles(in, state_path);
  const auto train_bytes = take<std::uint64_t>(in, state_path);
  const auto eval_bytes = take<std::uint64_t>(in, state_path);
  rltsc_sim::EnvironmentState env_state;
  try {
    env_state = rltsc_sim::read_environment_state(in);
  } catch (const std::runtime_error& error) {
    throw std::runtime_error("'" + state_path + "': " + error.what());
  }
  auto learner = std::make_unique<Learner>(config_.agent, observation_spec(env_->spec()), 0);
  learner->load(dir + "/learner.pt");
  auto buffer = make_buffer(config_, env_->spec());
  buffer->load(dir + "/replay.bin");
  try {
    env_->restore_state(env_state);
  } catch (const std::invalid_argument& error) {
    throw std::runtime_error("'" + state_path + "' is for another task: " + error.what());
  }
  learner_ = std::move(learner);
  buffer_ = std::move(buffer);
  env_steps_ = counters[0];
  agent_steps_ = counters[1];
  next_eval_ = counters[2];
  next_checkpoint_ = counters[3];
  updates_ = counters[4];
  episode_ = episode;
  eval_index_ = eval_index;
  episode_return_ = episode_return;
  last_return_ = last_return;
  update_seconds_ = update_seconds;
  last_eval_ = eval;
  last_metrics_ = metrics;
  rng_ = rng;
  step_ = rltsc_sim::TimeStep();
  step_.state = state;
  // Logs continue where the checkpoint was taken; later rows of the stopped run go.
  namespace fs = std::filesystem;
  const std::string& out = config_.train.output_dir;
  if (fs::exists(out + "/train.csv")) fs::resize_file(out + "/train.csv", train_bytes);
  if (fs::exists(out + "/eval.csv")) fs::resize_file(out + "/eval.csv", eval_bytes);
  std::printf("resumed from %s at %ld environment steps\n", dir.c_str(), env_steps_);
}

}  // namespace rltsc_agent
