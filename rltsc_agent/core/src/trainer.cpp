#include "rltsc_agent/trainer.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <future>
#include <sstream>

#include "rltsc_sim/statistics.h"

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

ObservationSpec observation_spec(const rltsc_sim::EnvironmentSpec& spec, int frame_stack) {
  ObservationSpec obs;
  obs.action_dim = spec.action_dim;
  obs.state_dim = spec.state_dim;
  obs.channels = 3 * frame_stack;  // the agent stacks frames itself
  obs.height = spec.image_height;
  obs.width = spec.image_width;
  return obs;
}

std::unique_ptr<ReplayBuffer> make_buffer(const ResolvedConfig& c, const rltsc_sim::EnvironmentSpec& spec,
                                          int streams) {
  std::vector<int64_t> frame_shape;
  if (c.agent.pixels()) frame_shape = {3, spec.image_height, spec.image_width};
  return std::make_unique<ReplayBuffer>(c.agent.replay_capacity / streams, frame_shape, spec.state_dim,
                                        spec.action_dim, c.agent.frame_stack);
}

std::vector<std::unique_ptr<EnvironmentSource>> local_sources(const ResolvedConfig& c) {
  std::vector<std::unique_ptr<EnvironmentSource>> sources;
  sources.push_back(std::make_unique<LocalEnvironment>(env_config(c)));
  return sources;
}

constexpr char kStateMagic[8] = {'R', 'L', 'T', 'S', 'C', 'T', 'R', '2'};
// Version 1: one training stream, its replay buffer in replay.bin. Still read,
// so that runs checkpointed before several streams existed can go on.
constexpr char kStateMagicV1[8] = {'R', 'L', 'T', 'S', 'C', 'T', 'R', '1'};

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

// What the learner acts on: the stacked frames, or the state vector.
torch::Tensor agent_observation(bool pixels, const FrameStack& frames, const rltsc_sim::TimeStep& step) {
  if (!pixels) return torch::tensor(std::vector<float>(step.state.begin(), step.state.end()));
  return frames.observation();
}

}  // namespace

EvalResult summarize(std::vector<double> returns) {
  const rltsc_sim::MeanStd stats = rltsc_sim::mean_and_std(returns);
  EvalResult r;
  r.mean = stats.mean;
  r.std = stats.std;
  r.returns = std::move(returns);
  return r;
}

std::string progress_line(const TrainerProgress& p) {
  const double done = p.env_steps_total > 0 ? static_cast<double>(p.env_steps) / p.env_steps_total : 0;
  char line[512];
  std::snprintf(line, sizeof(line),
                "[%s %s] env %ld/%ld (%.0f%%) | episode %d return %.1f | eval %.1f +- %.1f | "
                "critic %.4f | alpha %.4f | %.2f updates/s | elapsed %s ETA %s",
                p.mode.c_str(), p.task.c_str(), p.env_steps, p.env_steps_total, 100 * done, p.episodes,
                p.last_return, p.last_eval.mean, p.last_eval.std, p.metrics.critic_loss, p.metrics.alpha,
                p.updates_per_second, format_duration(p.elapsed_s).c_str(),
                p.eta_s < 0 ? "?" : format_duration(p.eta_s).c_str());
  return line;
}

Trainer::Trainer(const ResolvedConfig& config)
    : Trainer(config, local_sources(config), std::make_unique<LocalEnvironment>(env_config(config))) {}

Trainer::Trainer(const ResolvedConfig& config, std::vector<std::unique_ptr<EnvironmentSource>> training,
                 std::unique_ptr<EnvironmentSource> evaluation)
    : config_(config), eval_source_(std::move(evaluation)), rng_(config.train.seed) {
  prepare_training_process(config_.agent);
  if (training.empty()) throw std::invalid_argument("a trainer needs at least one training source");
  if (!eval_source_) throw std::invalid_argument("a trainer needs an evaluation source");
  const int n = static_cast<int>(training.size());
  for (auto& source : training) {
    Stream stream;
    stream.source = std::move(source);
    stream.frames = FrameStack(config_.agent.frame_stack);
    streams_.push_back(std::move(stream));
  }
  check_sources();
  const rltsc_sim::EnvironmentSpec& spec = eval_source_->spec();
  for (Stream& stream : streams_) stream.buffer = make_buffer(config_, spec, n);
  learner_ = std::make_unique<Learner>(config_.agent, observation_spec(spec, config_.agent.frame_stack),
                                       config_.train.seed);
}

void Trainer::check_sources() const {
  auto check = [&](const EnvironmentSource& source) {
    const rltsc_sim::EnvironmentSpec& spec = source.spec();
    auto refuse = [&](const std::string& what) {
      throw std::invalid_argument("environment source '" + source.name() + "' " + what);
    };
    if (spec.task != config_.train.task) refuse("runs task '" + spec.task + "', the config says '" + config_.train.task + "'");
    if (config_.train.action_repeat > 0 && spec.action_repeat != config_.train.action_repeat) {
      refuse("has action repeat " + std::to_string(spec.action_repeat) + ", the config says " +
             std::to_string(config_.train.action_repeat));
    }
    if (config_.agent.pixels() && (spec.image_width <= 0 || spec.image_height <= 0)) {
      refuse("does not render, mode '" + config_.agent.mode + "' learns from pixels");
    }
    const rltsc_sim::EnvironmentSpec& first = eval_source_->spec();
    if (spec.action_dim != first.action_dim || spec.state_dim != first.state_dim ||
        spec.image_width != first.image_width || spec.image_height != first.image_height) {
      refuse("has other action, state or image sizes than the evaluation source '" + eval_source_->name() + "'");
    }
  };
  check(*eval_source_);
  for (const Stream& stream : streams_) check(*stream.source);
}

std::vector<double> Trainer::choose_action(const Stream& stream) {
  const int dim = eval_source_->spec().action_dim;
  std::vector<double> action(dim);
  if (agent_steps_ < config_.agent.init_random_steps) {
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    for (double& a : action) a = uniform(rng_);
    return action;
  }
  const std::vector<float> chosen =
      learner_->act(agent_observation(config_.agent.pixels(), stream.frames, stream.step), false);
  std::copy(chosen.begin(), chosen.end(), action.begin());
  return action;
}

void Trainer::start_episode(Stream& stream, std::optional<std::uint64_t> seed) {
  stream.step = stream.source->reset(seed);
  stream.episode_return = 0;
  stream.needs_reset = false;
  if (config_.agent.pixels()) stream.frames.start(stream.step.frame);
  stream.buffer->add_first(stream.step.frame.empty() ? nullptr : stream.step.frame.rgb.data(),
                           stream.step.state);
}

Batch Trainer::sample_batch() {
  const int batch_size = config_.agent.batch_size;
  if (streams_.size() == 1) return streams_.front().buffer->sample(batch_size, rng_);
  // Uniform over all stored transitions: streams in proportion to their sizes.
  std::vector<double> sizes;
  for (const Stream& stream : streams_) sizes.push_back(static_cast<double>(stream.buffer->size()));
  std::discrete_distribution<int> pick(sizes.begin(), sizes.end());
  std::vector<int> counts(streams_.size(), 0);
  for (int i = 0; i < batch_size; ++i) ++counts[pick(rng_)];
  std::vector<Batch> parts;
  for (size_t s = 0; s < streams_.size(); ++s) {
    if (counts[s] > 0) parts.push_back(streams_[s].buffer->sample(counts[s], rng_));
  }
  return concatenate(parts);
}

EvalResult evaluate_policy(Learner& learner, EnvironmentSource& source, int frame_stack, int episodes,
                           const std::function<std::uint64_t(int)>& seed_of) {
  const bool pixels = learner.config().pixels();
  std::vector<double> returns;
  FrameStack frames(frame_stack);
  for (int e = 0; e < episodes; ++e) {
    try {
      rltsc_sim::TimeStep step = source.reset(seed_of(e));
      if (pixels) frames.start(step.frame);
      double total = 0;
      while (!step.last()) {
        const std::vector<float> a = learner.act(agent_observation(pixels, frames, step), true);
        step = source.step(std::vector<double>(a.begin(), a.end()));
        if (pixels) frames.push(step.frame);
        total += step.reward;
      }
      returns.push_back(total);
    } catch (const EpisodeInterrupted& interrupted) {
      std::fprintf(stderr, "evaluation episode %d on '%s' lost (%s); running it again\n", e,
                   source.name().c_str(), interrupted.what());
      --e;
    }
  }
  return summarize(returns);
}

EvalResult Trainer::evaluate() {
  // Evaluation episodes have their own seeds, apart from training's.
  const std::uint64_t base = 1000003ULL * (config_.train.seed + 1) + 1000ULL * eval_index_;
  const EvalResult result = evaluate_policy(*learner_, *eval_source_, config_.agent.frame_stack,
                                            config_.train.eval_episodes,
                                            [base](int e) { return base + e; });
  ++eval_index_;
  return result;
}

double estimate_remaining_seconds(double elapsed, long session_start_steps, long steps, long total) {
  if (steps >= total) return 0;
  const long done_here = steps - session_start_steps;
  if (done_here <= 0) return -1;
  return elapsed * static_cast<double>(total - steps) / done_here;
}

TrainerProgress Trainer::progress() const {
  TrainerProgress p;
  p.mode = config_.agent.mode;
  p.task = config_.train.task;
  p.env_steps = env_steps_;
  p.env_steps_total = config_.train.env_steps;
  p.agent_steps = agent_steps_;
  p.updates = updates_;
  p.episodes = episode_;
  p.last_return = last_return_;
  p.updates_per_second = updates_per_second();
  p.elapsed_s = elapsed_;
  // Unknown (-1) until the updates have started: random steps say nothing of their pace.
  p.eta_s = agent_steps_ < config_.agent.init_random_steps
                ? -1
                : estimate_remaining_seconds(elapsed_ - eta_origin_seconds_, eta_origin_steps_,
                                             env_steps_, config_.train.env_steps);
  p.last_eval = last_eval_;
  p.last_eval_env_steps = last_eval_steps_;
  p.metrics = last_metrics_;
  return p;
}

void Trainer::report_progress(double seconds) {
  if (reported_steps_ == env_steps_) return;  // an evaluation just reported this step
  reported_steps_ = env_steps_;
  elapsed_ = seconds;
  if (progress_callback_) return progress_callback_(progress());
  std::printf("%s\n", progress_line(progress()).c_str());
  std::fflush(stdout);
}

void Trainer::run_evaluation() {
  last_eval_ = evaluate();
  last_eval_steps_ = env_steps_;
  eval_csv_ << env_steps_ << ',' << last_eval_.mean << ',' << last_eval_.std << ','
            << last_eval_.returns.size() << '\n' << std::flush;
  next_eval_ = env_steps_ + config_.train.eval_every;
}

void Trainer::record_step(Stream& stream, const std::vector<double>& action) {
  stream.buffer->add_step(action, stream.step.reward, stream.step.discount,
                          stream.step.frame.empty() ? nullptr : stream.step.frame.rgb.data(),
                          stream.step.state);
  if (config_.agent.pixels()) stream.frames.push(stream.step.frame);
  stream.episode_return += stream.step.reward;
  ++agent_steps_;
  env_steps_ += stream.source->spec().action_repeat;
  if (!stream.step.last()) return;
  last_return_ = stream.episode_return;
  train_csv_ << env_steps_ << ',' << episode_ << ',' << stream.episode_return << ','
             << last_metrics_.critic_loss << ',' << last_metrics_.contrastive_loss << ','
             << last_metrics_.actor_loss << ',' << last_metrics_.alpha << ','
             << updates_per_second() << '\n' << std::flush;
  ++episode_;
  start_episode(stream, std::nullopt);
}

void Trainer::agent_step() {
  std::vector<std::vector<double>> actions;
  for (const Stream& stream : streams_) actions.push_back(choose_action(stream));
  if (agent_steps_ >= config_.agent.init_random_steps) {
    const auto update_start = Clock::now();
    const int updates = config_.agent.updates_per_step * static_cast<int>(streams_.size());
    for (int u = 0; u < updates; ++u) {
      last_metrics_ = learner_->update(sample_batch());
      ++updates_;
    }
    // Throughput of the updates themselves, not diluted by acting and evaluation.
    update_seconds_ += std::chrono::duration<double>(Clock::now() - update_start).count();
  }
  // Simulators step concurrently; their transitions are stored in stream order.
  std::vector<std::future<rltsc_sim::TimeStep>> steps;
  for (size_t s = 0; s < streams_.size(); ++s) {
    const auto policy = streams_.size() == 1 ? std::launch::deferred : std::launch::async;
    steps.push_back(std::async(policy, [this, s, &actions] { return streams_[s].source->step(actions[s]); }));
  }
  for (size_t s = 0; s < streams_.size(); ++s) {
    Stream& stream = streams_[s];
    try {
      stream.step = steps[s].get();
    } catch (const EpisodeInterrupted& interrupted) {
      std::fprintf(stderr, "training episode on '%s' lost (%s); starting a new one\n",
                   stream.source->name().c_str(), interrupted.what());
      start_episode(stream, std::nullopt);
      continue;
    } catch (const std::runtime_error& error) {
      throw SourceFailed("training source '" + stream.source->name() + "': " + error.what());
    }
    record_step(stream, actions[s]);
  }
}

EvalResult Trainer::run() {
  const std::string& dir = config_.train.output_dir;
  std::filesystem::create_directories(dir);
  const bool resuming = !config_.train.resume.empty();
  if (resuming) {
    load_checkpoint(config_.train.resume);
    eta_origin_steps_ = env_steps_;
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
  if (config_.agent.pixels()) std::printf("encoders: %s\n", encoder_precision(config_.agent).c_str());

  const auto start = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  if (!resuming) {
    // Stream s starts from seed + s: one seed, distinct streams.
    for (size_t s = 0; s < streams_.size(); ++s) start_episode(streams_[s], config_.train.seed + s);
    run_evaluation();
    report_progress(elapsed());
    next_checkpoint_ = config_.train.checkpoint_every;
  }
  for (Stream& stream : streams_) {
    if (stream.needs_reset) start_episode(stream, std::nullopt);
  }
  long next_log = (env_steps_ / config_.train.log_every + 1) * config_.train.log_every;
  while (env_steps_ < config_.train.env_steps && !stop_requested_) {
    const bool random_phase = agent_steps_ < config_.agent.init_random_steps;
    try {
      agent_step();
    } catch (const SourceFailed& failure) {
      // Every transition stored so far is kept; a stop (Ctrl-C) often takes the simulators too.
      save_checkpoint(dir + "/checkpoint");
      if (stop_requested_) break;
      throw;
    }
    if (random_phase && agent_steps_ >= config_.agent.init_random_steps) {
      eta_origin_steps_ = env_steps_;
      eta_origin_seconds_ = elapsed();
    }
    if (env_steps_ >= next_eval_) {
      run_evaluation();
      report_progress(elapsed());
    }
    if (config_.train.checkpoint_every > 0 && env_steps_ >= next_checkpoint_ &&
        env_steps_ < config_.train.env_steps) {
      save_checkpoint(dir + "/checkpoint");
      next_checkpoint_ += config_.train.checkpoint_every;
    }
    if (env_steps_ >= next_log) {
      report_progress(elapsed());
      next_log += config_.train.log_every;
    }
  }
  if (stop_requested_) {
    save_checkpoint(dir + "/checkpoint");
    std::printf("stopped at %ld environment steps; checkpoint in %s/checkpoint\n", env_steps_, dir.c_str());
    return last_eval_;
  }
  if (next_eval_ != env_steps_ + config_.train.eval_every) run_evaluation();  // off-schedule end
  learner_->save(dir + "/learner.pt");
  save_checkpoint(dir + "/checkpoint");
  report_progress(elapsed());
  return last_eval_;
}

void Trainer::save_checkpoint(const std::string& dir) {
  namespace fs = std::filesystem;
  const std::string tmp = dir + ".tmp", old = dir + ".old";
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  learner_->save(tmp + "/learner.pt");
  for (size_t s = 0; s < streams_.size(); ++s) {
    streams_[s].buffer->save(tmp + "/replay_" + std::to_string(s) + ".bin");
  }
  {
    std::ofstream out(tmp + "/trainer.state", std::ios::binary);
    out.write(kStateMagic, sizeof(kStateMagic));
    for (long v : {env_steps_, agent_steps_, next_eval_, next_checkpoint_, updates_}) put(out, v);
    put(out, episode_);
    put(out, eval_index_);
    put(out, last_return_);
    put(out, update_seconds_);
    put(out, last_eval_.mean);
    put(out, last_eval_.std);
    put(out, last_eval_steps_);
    put_doubles(out, last_eval_.returns);
    for (double v : {last_metrics_.critic_loss, last_metrics_.contrastive_loss, last_metrics_.actor_loss,
                     last_metrics_.alpha_loss, last_metrics_.alpha, last_metrics_.q_mean}) {
      put(out, v);
    }
    std::ostringstream rng;
    rng << rng_;
    put_string(out, rng.str());
    put<std::uint64_t>(out, file_size_or_zero(config_.train.output_dir + "/train.csv"));
    put<std::uint64_t>(out, file_size_or_zero(config_.train.output_dir + "/eval.csv"));
    put<std::uint64_t>(out, streams_.size());
    for (const Stream& stream : streams_) {
      put(out, stream.episode_return);
      put_doubles(out, stream.step.state);
      const bool restorable = stream.source->restorable();
      put<std::uint8_t>(out, restorable);
      if (restorable) rltsc_sim::write_environment_state(out, stream.source->save_state());
    }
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
  const bool version1 = in && std::memcmp(magic, kStateMagicV1, sizeof(magic)) == 0;
  if (!in || (!version1 && std::memcmp(magic, kStateMagic, sizeof(magic)) != 0)) {
    throw std::runtime_error("'" + state_path + "' is not an RLTSC trainer state of this version");
  }
  struct SavedStream {
    double episode_return = 0;
    std::vector<double> state;
    std::optional<rltsc_sim::EnvironmentState> env;
  };
  auto take_env = [&]() {
    try {
      return rltsc_sim::read_environment_state(in);
    } catch (const std::runtime_error& error) {
      throw std::runtime_error("'" + state_path + "': " + error.what());
    }
  };
  // Everything is read into fresh objects first: a bad file changes nothing.
  long counters[5];
  for (long& v : counters) v = take<long>(in, state_path);
  const int episode = take<int>(in, state_path), eval_index = take<int>(in, state_path);
  std::vector<SavedStream> saved(version1 ? 1 : 0);
  if (version1) saved[0].episode_return = take<double>(in, state_path);
  const double last_return = take<double>(in, state_path);
  const double update_seconds = take<double>(in, state_path);
  EvalResult eval;
  eval.mean = take<double>(in, state_path);
  eval.std = take<double>(in, state_path);
  const long eval_steps = version1 ? counters[2] - config_.train.eval_every : take<long>(in, state_path);
  eval.returns = take_doubles(in, state_path);
  UpdateMetrics metrics;
  for (double* v : {&metrics.critic_loss, &metrics.contrastive_loss, &metrics.actor_loss,
                    &metrics.alpha_loss, &metrics.alpha, &metrics.q_mean}) {
    *v = take<double>(in, state_path);
  }
  std::mt19937_64 rng;
  std::istringstream(take_string(in, state_path)) >> rng;
  if (version1) saved[0].state = take_doubles(in, state_path);
  const auto train_bytes = take<std::uint64_t>(in, state_path);
  const auto eval_bytes = take<std::uint64_t>(in, state_path);
  if (version1) {
    saved[0].env = take_env();
  } else {
    const auto count = take<std::uint64_t>(in, state_path);
    if (count == 0 || count > 64) throw std::runtime_error("'" + state_path + "' is corrupt (stream count)");
    saved.resize(count);
    for (SavedStream& stream : saved) {
      if (!in) break;
      stream.episode_return = take<double>(in, state_path);
      stream.state = take_doubles(in, state_path);
      if (take<std::uint8_t>(in, state_path) != 0) stream.env = take_env();
    }
  }
  if (saved.size() != streams_.size()) {
    throw std::runtime_error("'" + state_path + "' holds " + std::to_string(saved.size()) +
                             " training streams, this run has " + std::to_string(streams_.size()));
  }
  auto replay_file = [&](size_t s) {
    return dir + (version1 ? std::string("/replay.bin") : "/replay_" + std::to_string(s) + ".bin");
  };
  const rltsc_sim::EnvironmentSpec& spec = eval_source_->spec();
  auto learner = std::make_unique<Learner>(config_.agent, observation_spec(spec, config_.agent.frame_stack), 0);
  learner->load(dir + "/learner.pt");
  std::vector<std::unique_ptr<ReplayBuffer>> buffers;
  for (size_t s = 0; s < streams_.size(); ++s) {
    buffers.push_back(make_buffer(config_, spec, static_cast<int>(streams_.size())));
    buffers.back()->load(replay_file(s));
  }
  // Sources last: restoring one is the only step that changes something outside.
  for (size_t s = 0; s < streams_.size(); ++s) {
    Stream& stream = streams_[s];
    stream.needs_reset = !(saved[s].env && stream.source->restorable());
    if (stream.needs_reset) continue;
    try {
      stream.source->restore_state(*saved[s].env);
      if (config_.agent.pixels()) stream.frames.assign(saved[s].env->frames);
    } catch (const std::invalid_argument& error) {
      throw std::runtime_error("'" + state_path + "' is for another task: " + error.what());
    }
  }
  learner_ = std::move(learner);
  for (size_t s = 0; s < streams_.size(); ++s) {
    Stream& stream = streams_[s];
    stream.buffer = std::move(buffers[s]);
    stream.episode_return = saved[s].episode_return;
    stream.step = rltsc_sim::TimeStep();
    stream.step.state = saved[s].state;
  }
  env_steps_ = counters[0];
  agent_steps_ = counters[1];
  next_eval_ = counters[2];
  next_checkpoint_ = counters[3];
  updates_ = counters[4];
  episode_ = episode;
  eval_index_ = eval_index;
  last_return_ = last_return;
  update_seconds_ = update_seconds;
  last_eval_ = eval;
  last_eval_steps_ = eval_steps;
  last_metrics_ = metrics;
  rng_ = rng;
  // Logs continue where the checkpoint was taken; later rows of the stopped run go.
  namespace fs = std::filesystem;
  const std::string& out = config_.train.output_dir;
  if (fs::exists(out + "/train.csv")) fs::resize_file(out + "/train.csv", train_bytes);
  if (fs::exists(out + "/eval.csv")) fs::resize_file(out + "/eval.csv", eval_bytes);
  std::printf("resumed from %s at %ld environment steps\n", dir.c_str(), env_steps_);
}

}  // namespace rltsc_agent
