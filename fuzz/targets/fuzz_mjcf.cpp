// MJCF models from bytes, loaded the way load_task loads them: the first
// byte picks the task (its low bits) and whether to render (bit 7); the
// rest is the model file, written beside a link to the suite's common/
// includes. A model that loads is reset, stepped and observed; only a
// crash, hang, leak or sanitizer report counts (an exception is an answer).

#include <cstdlib>

#include "rltsc_sim/environment.h"
#include "rltsc_sim/task.h"
#include "scratch.h"

namespace {

using namespace rltsc_sim;

const std::filesystem::path& model_dir() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d = rltsc_fuzz::scratch_dir("mjcf");
    std::error_code ignored;
    std::filesystem::create_directory_symlink(default_mjcf_dir() + "/common", d / "common", ignored);
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  rltsc_fuzz::quiet_ros_logs();
  if (const char* dir = std::getenv("RLTSC_FUZZ_WRITE_SEEDS")) {  // the six models, one per task
    std::filesystem::create_directories(dir);
    const std::vector<TaskInfo>& tasks = registered_tasks();
    for (std::size_t t = 0; t < tasks.size(); ++t) {
      const std::vector<std::uint8_t> model =
          rltsc_fuzz::read_file(default_mjcf_dir() + "/" + tasks[t].mjcf_file);
      std::vector<std::uint8_t> seed{static_cast<std::uint8_t>(t | (t == 0 ? 0x80 : 0))};
      seed.insert(seed.end(), model.begin(), model.end());
      rltsc_fuzz::write_file(std::filesystem::path(dir) / tasks[t].name, seed.data(), seed.size());
    }
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::vector<TaskInfo>& tasks = registered_tasks();
  EnvironmentConfig config;
  config.task = tasks[(data[0] & 0x7f) % tasks.size()].name;
  config.render = (data[0] & 0x80) != 0;
  config.image_width = config.image_height = 16;
  config.mjcf_path = (model_dir() / "model.xml").string();
  rltsc_fuzz::write_file(config.mjcf_path, data + 1, size - 1);
  // What load_task does with it; an exception is the error it answers with.
  try {
    Environment env(config);
    TimeStep step = env.reset(0);
    const std::vector<double> action(env.spec().action_dim, 0.5);
    for (int i = 0; i < 3 && !step.last(); ++i) step = env.step(action);
    if (static_cast<int>(env.state_observation().size()) != env.spec().state_dim) std::abort();
    encode_environment_state(env.save_state());
  } catch (const std::exception&) {
  }
  return 0;
}
