// Checkpoints from bytes, loaded the way `rltsc_train resume=DIR` loads
// them (Trainer::load_checkpoint): the first byte picks the file the rest
// replaces (trainer.state, learner.pt, replay_0.bin) in a real checkpoint
// of a tiny sac_state run made at start-up. A load that fails must change
// nothing in the trainer.

#include <cstdlib>

#include "rltsc_agent/config.h"
#include "rltsc_agent/trainer.h"
#include "scratch.h"

namespace {

using namespace rltsc_agent;
namespace fs = std::filesystem;

const char* const kFiles[] = {"trainer.state", "learner.pt", "replay_0.bin"};

ResolvedConfig tiny_run(const fs::path& output_dir) {
  return resolve_config(
      default_config_dir(),
      {"mode=sac_state", "task=cartpole_swingup", "env_steps=320", "eval_every=320", "eval_episodes=1",
       "init_random_steps=100", "batch_size=16", "hidden_dim=32", "feature_dim=8", "replay_capacity=400",
       "threads=1", "log_every=320", "checkpoint_every=0", "output_dir=" + output_dir.string()});
}

fs::path scratch;
std::unique_ptr<Trainer> trainer;

// A real checkpoint to mutate one file of.
fs::path template_checkpoint() {
  static const fs::path dir = [] {
    const fs::path run = scratch / "template_run";
    fs::remove_all(run);
    Trainer(tiny_run(run)).run();
    return run / "checkpoint";
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  scratch = rltsc_fuzz::scratch_dir("checkpoint");
  std::freopen("/dev/null", "w", stdout);  // the trainer's progress lines
  const fs::path checkpoint = template_checkpoint();
  if (const char* dir = std::getenv("RLTSC_FUZZ_WRITE_SEEDS")) {
    fs::create_directories(dir);
    for (std::uint8_t f = 0; f < 3; ++f) {
      std::vector<std::uint8_t> seed{f};
      const std::vector<std::uint8_t> file = rltsc_fuzz::read_file(checkpoint / kFiles[f]);
      seed.insert(seed.end(), file.begin(), file.end());
      rltsc_fuzz::write_file(fs::path(dir) / kFiles[f], seed.data(), seed.size());
    }
    std::exit(0);
  }
  trainer = std::make_unique<Trainer>(tiny_run(scratch / "resumed_run"));
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const fs::path input = scratch / "input";
  fs::remove_all(input);
  fs::copy(template_checkpoint(), input);
  rltsc_fuzz::write_file(input / kFiles[data[0] % 3], data + 1, size - 1);
  const long env_steps = trainer->progress().env_steps;
  const std::int64_t updates = trainer->learner().update_count();
  try {
    trainer->load_checkpoint(input.string());
  } catch (const std::exception&) {
    // rltsc_train stops with this message; the trainer must be as it was
    if (trainer->progress().env_steps != env_steps || trainer->learner().update_count() != updates)
      std::abort();
  }
  return 0;
}
