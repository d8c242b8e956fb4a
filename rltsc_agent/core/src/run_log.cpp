#include "rltsc_agent/run_log.h"

#include <cstdio>
#include <filesystem>
#include <stdexcept>

namespace rltsc_agent {
namespace {

std::string format_duration(double seconds) {
  char text[32];
  const long s = static_cast<long>(seconds);
  std::snprintf(text, sizeof(text), "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return text;
}

std::uint64_t file_size_or_zero(const std::string& path) {
  std::error_code error;
  const auto size = std::filesystem::file_size(path, error);
  return error ? 0 : size;
}

}  // namespace

double estimate_remaining_seconds(double elapsed, long session_start_steps, long steps, long total) {
  if (steps >= total) return 0;
  const long done_here = steps - session_start_steps;
  if (done_here <= 0) return -1;
  return elapsed * static_cast<double>(total - steps) / done_here;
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

RunLog::RunLog(const std::string& dir)
    : train_path_(dir + "/train.csv"),
      eval_path_(dir + "/eval.csv"),
      levels_path_(dir + "/eval_levels.csv") {}

RunLog RunLog::start(const std::string& dir) {
  RunLog log(dir);
  log.train_.open(log.train_path_, std::ios::trunc);
  log.eval_.open(log.eval_path_, std::ios::trunc);
  if (!log.train_ || !log.eval_) throw std::runtime_error("cannot write logs in '" + dir + "'");
  log.train_
      << "env_steps,episode,episode_return,critic_loss,contrastive_loss,actor_loss,alpha,updates_per_s\n"
      << std::flush;
  log.eval_ << "env_steps,eval_mean,eval_std,episodes\n" << std::flush;
  std::filesystem::remove(log.levels_path_);  // a fresh run's own, written from its first row
  if (!log.train_ || !log.eval_)
    throw std::runtime_error("writing the logs in '" + dir + "' failed (disk full?)");
  return log;
}

RunLog RunLog::resume(const std::string& dir, std::uint64_t train_bytes, std::uint64_t eval_bytes,
                      std::uint64_t levels_bytes) {
  namespace fs = std::filesystem;
  RunLog log(dir);
  if (fs::exists(log.train_path_)) fs::resize_file(log.train_path_, train_bytes);
  if (fs::exists(log.eval_path_)) fs::resize_file(log.eval_path_, eval_bytes);
  if (fs::exists(log.levels_path_)) {
    if (levels_bytes == 0)
      fs::remove(log.levels_path_);  // rows written after the checkpoint only
    else
      fs::resize_file(log.levels_path_, levels_bytes);
  }
  log.train_.open(log.train_path_, std::ios::app);
  log.eval_.open(log.eval_path_, std::ios::app);
  if (!log.train_ || !log.eval_) throw std::runtime_error("cannot write logs in '" + dir + "'");
  return log;
}

void RunLog::episode(long env_steps, int episode, double episode_return, const UpdateMetrics& m,
                     double updates_per_second) {
  train_ << env_steps << ',' << episode << ',' << episode_return << ',' << m.critic_loss << ','
         << m.contrastive_loss << ',' << m.actor_loss << ',' << m.alpha << ',' << updates_per_second << '\n'
         << std::flush;
  if (!train_) throw std::runtime_error("writing '" + train_path_ + "' failed (disk full or not writable)");
}

void RunLog::evaluation(long env_steps, const EvalResult& result) {
  eval_ << env_steps << ',' << result.mean << ',' << result.std << ',' << result.returns.size() << '\n'
        << std::flush;
  if (!eval_) throw std::runtime_error("writing '" + eval_path_ + "' failed (disk full or not writable)");
}

void RunLog::level_evaluation(long env_steps, const std::string& level, double strength,
                              const EvalResult& result) {
  if (!levels_.is_open()) {
    const bool fresh = file_size_or_zero(levels_path_) == 0;
    levels_.open(levels_path_, std::ios::app);
    if (fresh) levels_ << "env_steps,level,strength,eval_mean,eval_std,episodes\n";
  }
  levels_ << env_steps << ',' << level << ',' << strength << ',' << result.mean << ',' << result.std << ','
          << result.returns.size() << '\n'
          << std::flush;
  if (!levels_) throw std::runtime_error("writing '" + levels_path_ + "' failed (disk full or not writable)");
}

std::uint64_t RunLog::levels_bytes() const { return file_size_or_zero(levels_path_); }

std::uint64_t RunLog::train_bytes() const { return file_size_or_zero(train_path_); }
std::uint64_t RunLog::eval_bytes() const { return file_size_or_zero(eval_path_); }

}  // namespace rltsc_agent
