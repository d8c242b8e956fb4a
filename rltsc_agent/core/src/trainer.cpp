#include "rltsc_agent/trainer.h"

#include <ATen/record_function.h>

#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <future>

#include "rltsc_sim/task_file.h"

namespace rltsc_agent {
rltsc_sim::EnvironmentConfig env_config(const ResolvedConfig& c) {
  rltsc_sim::EnvironmentConfig e;
  e.task = c.train.task;
  e.action_repeat = c.train.action_repeat;
  e.frame_stack = c.agent.frame_stack;
  e.render = c.agent.pixels();
  e.randomize = c.train.randomize;
  return e;
}

rltsc_sim::EnvironmentConfig eval_env_config(const ResolvedConfig& c, const std::string& level) {
  rltsc_sim::EnvironmentConfig e = env_config(c);
  for (const auto& [key, value] : c.train.eval_randomize) e.randomize[key] = value;
  if (!level.empty()) e.randomize["visual.level"] = level;
  // Test worlds: the held-out half of the world seeds (no training episode draws one).
  e.randomize["held_out"] = "true";
  return e;
}

namespace {

using Clock = std::chrono::steady_clock;

std::vector<std::unique_ptr<EnvironmentSource>> local_sources(const ResolvedConfig& c) {
  std::vector<std::unique_ptr<EnvironmentSource>> sources;
  sources.push_back(std::make_unique<LocalEnvironment>(env_config(c)));
  return sources;
}

}  // namespace

Trainer::Trainer(const ResolvedConfig& config)
    : Trainer(config, local_sources(config), std::make_unique<LocalEnvironment>(eval_env_config(config))) {}

Trainer::Trainer(const ResolvedConfig& config, std::vector<std::unique_ptr<EnvironmentSource>> training,
                 std::unique_ptr<EnvironmentSource> evaluation)
    : config_(config), task_name_(task_name(config.train.task)), eval_source_(std::move(evaluation)) {
  run_.rng.seed(config.train.seed);
  prepare_training_process(config_.agent);
  if (training.empty()) throw std::invalid_argument("a trainer needs at least one training source");
  if (!eval_source_) throw std::invalid_argument("a trainer needs an evaluation source");
  for (auto& source : training) {
    Stream stream;
    stream.source = std::move(source);
    stream.frames = FrameStack(config_.agent.frame_stack);
    streams_.push_back(std::move(stream));
  }
  check_sources();
  for (Stream& stream : streams_) stream.buffer = make_buffer();
  for (const std::string& level : config_.train.eval_level_list())
    level_sources_.emplace_back(level, std::make_unique<LocalEnvironment>(eval_env_config(config_, level)));
  learner_ = std::make_unique<Learner>(
      config_.agent, observation_spec(eval_source_->spec(), config_.agent.frame_stack), config_.train.seed);
}

std::unique_ptr<ReplayBuffer> Trainer::make_buffer() const {
  const rltsc_sim::EnvironmentSpec& spec = eval_source_->spec();
  std::vector<int64_t> frame_shape;
  if (config_.agent.pixels()) frame_shape = {spec.image_channels, spec.image_height, spec.image_width};
  const int capacity = config_.agent.replay_capacity / static_cast<int>(streams_.size());
  return std::make_unique<ReplayBuffer>(capacity, frame_shape, spec.state_dim, spec.action_dim,
                                        config_.agent.frame_stack);
}

void Trainer::check_sources() const {
  auto check = [&](const EnvironmentSource& source) {
    const rltsc_sim::EnvironmentSpec& spec = source.spec();
    auto refuse = [&](const std::string& what) {
      throw std::invalid_argument("environment source '" + source.name() + "' " + what);
    };
    if (spec.task != task_name_)
      refuse("runs task '" + spec.task + "', the config says '" + task_name_ + "'");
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
      refuse("has other action, state or image sizes than the evaluation source '" + eval_source_->name() +
             "'");
    }
  };
  check(*eval_source_);
  for (const Stream& stream : streams_) check(*stream.source);
}

std::vector<double> Trainer::choose_action(const Stream& stream) {
  RECORD_USER_SCOPE("choose_action");
  const int dim = eval_source_->spec().action_dim;
  std::vector<double> action(dim);
  if (run_.agent_steps < config_.agent.init_random_steps) {
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    for (double& a : action) a = uniform(run_.rng);
    return action;
  }
  const std::vector<float> chosen =
      learner_->act(policy_observation(config_.agent.pixels(), stream.frames, stream.step), false);
  std::copy(chosen.begin(), chosen.end(), action.begin());
  return action;
}

void Trainer::start_episode(Stream& stream, std::optional<std::uint64_t> seed) {
  stream.needs_reset = true;  // until the reset is through: a checkpoint meanwhile keeps no episode
  stream.step = stream.source->reset(seed);
  stream.episode_return = 0;
  stream.needs_reset = false;
  if (config_.agent.pixels()) stream.frames.start(stream.step.frame);
  stream.buffer->add_first(stream.step.frame.empty() ? nullptr : stream.step.frame.rgb.data(),
                           stream.step.state);
}

Batch Trainer::sample_batch() {
  RECORD_USER_SCOPE("sample_batch");
  std::vector<const ReplayBuffer*> buffers;
  for (const Stream& stream : streams_) buffers.push_back(stream.buffer.get());
  return sample_across(buffers, config_.agent.batch_size, run_.rng);
}

EvalResult Trainer::evaluate_on(EnvironmentSource& source) {
  // Evaluation episodes have their own seeds, apart from training's.
  const std::uint64_t base = 1000003ULL * (config_.train.seed + 1) + 1000ULL * run_.eval_index;
  return evaluate_policy(
      *learner_, source, config_.agent.frame_stack, config_.train.eval_episodes,
      [base](int e) { return base + e; }, {}, [this] { return stop_requested_.load(); });
}

EvalResult Trainer::evaluate() {
  const EvalResult result = evaluate_on(*eval_source_);
  ++run_.eval_index;
  return result;
}

TrainerProgress Trainer::progress() const {
  TrainerProgress p;
  p.mode = config_.agent.mode;
  p.task = task_name_;
  p.env_steps = run_.env_steps;
  p.env_steps_total = config_.train.env_steps;
  p.agent_steps = run_.agent_steps;
  p.lost_steps = run_.lost_steps;
  p.updates = run_.updates;
  p.episodes = run_.episode;
  p.last_return = run_.last_return;
  p.updates_per_second = updates_per_second();
  for (const Stream& stream : streams_) p.replay_size += stream.buffer->size();
  p.replay_capacity = config_.agent.replay_capacity;
  p.elapsed_s = elapsed_;
  // Unknown (-1) until the updates have started: random steps say nothing of their pace.
  p.eta_s = run_.agent_steps < config_.agent.init_random_steps
                ? -1
                : estimate_remaining_seconds(elapsed_ - eta_origin_seconds_, eta_origin_steps_,
                                             run_.env_steps, config_.train.env_steps);
  p.last_eval = run_.last_eval;
  p.last_eval_env_steps = run_.last_eval_steps;
  p.metrics = run_.last_metrics;
  return p;
}

void Trainer::report_progress(double seconds) {
  RECORD_USER_SCOPE("report_progress");
  if (reported_steps_ == run_.env_steps) return;  // an evaluation just reported this step
  reported_steps_ = run_.env_steps;
  elapsed_ = seconds;
  if (progress_callback_) return progress_callback_(progress());
  std::printf("%s\n", progress_line(progress()).c_str());
  std::fflush(stdout);
}

void Trainer::run_evaluation() {
  RECORD_USER_SCOPE("run_evaluation");
  run_.last_eval = evaluate_on(*eval_source_);
  // The same episode seeds on every level, so that levels differ by their look alone.
  for (auto& [level, source] : level_sources_) {
    const double strength = source->environment().randomization().visual.strength;
    log_->level_evaluation(run_.env_steps, level, strength, evaluate_on(*source));
  }
  ++run_.eval_index;
  run_.last_eval_steps = run_.env_steps;
  log_->evaluation(run_.env_steps, run_.last_eval);
  run_.next_eval = run_.env_steps + config_.train.eval_every;
}

void Trainer::record_step(Stream& stream, const std::vector<double>& action) {
  RECORD_USER_SCOPE("record_step");
  stream.buffer->add_step(action, stream.step.reward, stream.step.discount,
                          stream.step.frame.empty() ? nullptr : stream.step.frame.rgb.data(),
                          stream.step.state);
  if (config_.agent.pixels()) stream.frames.push(stream.step.frame);
  stream.episode_return += stream.step.reward;
  ++run_.agent_steps;
  run_.env_steps += stream.source->spec().action_repeat;
  if (!stream.step.last()) return;
  run_.last_return = stream.episode_return;
  log_->episode(run_.env_steps, run_.episode, stream.episode_return, run_.last_metrics, updates_per_second());
  ++run_.episode;
  start_episode(stream, std::nullopt);
}

void Trainer::agent_step() {
  std::vector<std::vector<double>> actions;
  for (const Stream& stream : streams_) actions.push_back(choose_action(stream));
  if (run_.agent_steps >= config_.agent.init_random_steps) {
    const auto update_start = Clock::now();
    const int updates = config_.agent.updates_per_step * static_cast<int>(streams_.size());
    for (int u = 0; u < updates; ++u) {
      const Batch batch = sample_batch();
      RECORD_USER_SCOPE("update");  // the learner's own parts inside (update_sections.h)
      run_.last_metrics = learner_->update(batch);
      ++run_.updates;
    }
    // Throughput of the updates themselves, not diluted by acting and evaluation.
    run_.update_seconds += std::chrono::duration<double>(Clock::now() - update_start).count();
  }
  // Simulators step concurrently; their transitions are stored in stream order.
  std::vector<std::future<rltsc_sim::TimeStep>> steps;
  for (size_t s = 0; s < streams_.size(); ++s) {
    const auto policy = streams_.size() == 1 ? std::launch::deferred : std::launch::async;
    steps.push_back(std::async(policy, [this, s, &actions] {
      RECORD_USER_SCOPE("step_environment");  // timed where it runs on this thread (one stream)
      return streams_[s].source->step(actions[s]);
    }));
  }
  for (size_t s = 0; s < streams_.size(); ++s) {
    Stream& stream = streams_[s];
    try {
      stream.step = steps[s].get();
    } catch (const EpisodeInterrupted& interrupted) {
      ++run_.lost_steps;
      std::fprintf(stderr, "training episode on '%s' lost (%s); starting a new one (%ld steps lost so far)\n",
                   stream.source->name().c_str(), interrupted.what(), run_.lost_steps);
      start_episode(stream, std::nullopt);
      continue;
    } catch (const std::runtime_error& error) {
      stream.needs_reset = true;  // its episode is gone with it
      throw SourceFailed("training source '" + stream.source->name() + "': " + error.what());
    }
    record_step(stream, actions[s]);
  }
}

bool Trainer::open_run() {
  const std::string& dir = config_.train.output_dir;
  std::filesystem::create_directories(dir);
  const bool fresh = config_.train.resume.empty();
  if (fresh) {
    log_ = RunLog::start(dir);
  } else {
    load_checkpoint(config_.train.resume);
    eta_origin_steps_ = run_.env_steps;
  }
  const std::string yaml = to_yaml(config_);
  std::ofstream config_file(dir + "/config.yaml");
  config_file << yaml;
  config_file.close();
  if (!config_file)
    throw std::runtime_error("writing '" + dir + "/config.yaml' failed (disk full or not writable)");
  if (rltsc_sim::is_task_file(config_.train.task)) {
    // The file's text as trained on: the user's copy may change later.
    std::ofstream task_copy(dir + "/task.yaml");
    task_copy << rltsc_sim::load_task_file(config_.train.task).file_text;
    if (!task_copy)
      throw std::runtime_error("writing '" + dir + "/task.yaml' failed (disk full or not writable)");
  }
  std::printf("resolved config:\n%s", yaml.c_str());
  if (config_.agent.pixels()) std::printf("encoders: %s\n", encoder_precision(config_.agent).c_str());
  return fresh;
}

void Trainer::train_to_end(bool fresh, const std::function<double()>& elapsed) {
  if (fresh) {
    run_.next_checkpoint = config_.train.checkpoint_every;
    // Stream s starts from seed + s: one seed, distinct streams.
    for (size_t s = 0; s < streams_.size(); ++s) start_episode(streams_[s], config_.train.seed + s);
  }
  for (Stream& stream : streams_) {
    if (stream.needs_reset) start_episode(stream, std::nullopt);
  }
  // Due at step 0, and on resume when a fault or a stop interrupted it.
  if (run_.env_steps >= run_.next_eval) {
    run_evaluation();
    report_progress(elapsed());
  }
  long next_log = (run_.env_steps / config_.train.log_every + 1) * config_.train.log_every;
  while (run_.env_steps < config_.train.env_steps && !stop_requested_) {
    const bool random_phase = run_.agent_steps < config_.agent.init_random_steps;
    agent_step();
    if (random_phase && run_.agent_steps >= config_.agent.init_random_steps) {
      eta_origin_steps_ = run_.env_steps;
      eta_origin_seconds_ = elapsed();
    }
    if (run_.env_steps >= run_.next_eval) {
      run_evaluation();
      report_progress(elapsed());
    }
    if (config_.train.checkpoint_every > 0 && run_.env_steps >= run_.next_checkpoint &&
        run_.env_steps < config_.train.env_steps) {
      save_checkpoint(config_.train.output_dir + "/checkpoint");
      run_.next_checkpoint += config_.train.checkpoint_every;
    }
    if (run_.env_steps >= next_log) {
      report_progress(elapsed());
      next_log += config_.train.log_every;
    }
  }
  if (stop_requested_) return;
  if (run_.next_eval != run_.env_steps + config_.train.eval_every) run_evaluation();  // off-schedule end
}

EvalResult Trainer::run() {
  const std::string& dir = config_.train.output_dir;
  const bool fresh = open_run();
  const auto start = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  // Every way out below writes the checkpoint once: finished, stopped (Ctrl-C
  // anywhere, often taking the simulators with it) or failed (a simulator in
  // training, evaluation or a reset; a log that cannot be written).
  std::exception_ptr failure;
  try {
    train_to_end(fresh, elapsed);
  } catch (const std::exception&) {
    if (!stop_requested_) failure = std::current_exception();
  }
  const bool finished = !failure && !stop_requested_;
  if (finished) {
    // learner.pt marks a finished run (rltsc_sweep, tools/evidence.sh): never a partial one.
    learner_->save(dir + "/learner.pt.tmp");
    std::filesystem::rename(dir + "/learner.pt.tmp", dir + "/learner.pt");
  }
  save_checkpoint(dir + "/checkpoint");
  if (failure) {
    std::fprintf(stderr, "training failed at %ld environment steps; checkpoint in %s/checkpoint\n",
                 run_.env_steps, dir.c_str());
    std::rethrow_exception(failure);
  }
  if (finished) {
    report_progress(elapsed());
  } else {
    std::printf("stopped at %ld environment steps; checkpoint in %s/checkpoint\n", run_.env_steps,
                dir.c_str());
  }
  return run_.last_eval;
}

}  // namespace rltsc_agent
