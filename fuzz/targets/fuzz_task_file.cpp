// Task files from bytes, read the way rltsc_train, rltsc_task check and a
// simulator's load_task read them (rltsc_sim::load_task_text): every input
// either loads or is refused with a TaskFileError (or another
// std::invalid_argument / std::runtime_error); one that loads is reset and
// stepped a few times, so its terms are evaluated too. Plugins are not
// loaded here: a fuzzed library name would dlopen whatever the system has.

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "rltsc_sim/environment.h"
#include "rltsc_sim/task_file.h"
#include "scratch.h"

namespace {

namespace fs = std::filesystem;

std::string suite_task_files() {
  const char* source = std::getenv("RLTSC_SOURCE_DIR");
  return std::string(source && *source ? source : RLTSC_SOURCE_DIR) + "/config/task_files";
}

void write_seeds(const fs::path& dir) {
  fs::create_directories(dir);
  for (const auto& entry : fs::directory_iterator(suite_task_files())) {
    if (entry.path().extension() != ".yaml") continue;
    std::ifstream in(entry.path());
    std::stringstream text;
    text << in.rdbuf();
    std::ofstream(dir / entry.path().filename()) << text.str();
  }
  // Terms the suite files do not use.
  std::ofstream(dir / "vocabulary.yaml")
      << "name: vocabulary\nmodel: package://rltsc_sim/mjcf/arm.xml\nsubsteps: 4\nepisode_length: 20\n"
         "actuators: [{name: shoulder, range: [0, 1]}, elbow]\ncommand: {scale: [2, 3], offset: [0, 1]}\n"
         "observation:\n  - positions: {of: [site/tip, body/target], frame: body/base, axes: xz}\n"
         "  - sensors: all\n  - controls: all\n  - quantity: {coordinate: {of: site/tip, axis: y, frame: "
         "body/hand}}\n"
         "reward: {sum: [{control_norm: all}, {tolerance: {of: {height: site/tip}, bounds: [0.1, .inf], "
         "margin: 0.1,"
         " sigmoid: tanh_squared}}], weights: [-0.1, 1]}\n"
         "termination: [{of: {height: site/tip}, below: 0.01}, {of: {joint_velocity: elbow}, outside: [-20, "
         "20]}]\n"
         "reset:\n  - place: target\n    spherical: {azimuth: [0, 2pi], elevation: [0, 0.5], radius: [0.1, "
         "0.3],"
         " center: [0, 0, 0.05]}\n  - joint_velocity: all\n    normal: {mean: 0, std: 0.1}\nsettle: 5\n"
         "success: {return_at_least: 10}\n";
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* dir = std::getenv("RLTSC_FUZZ_WRITE_SEEDS")) {
    write_seeds(dir);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (text.find("plugin") != std::string::npos) return 0;
  static const std::string base_dir = rltsc_fuzz::scratch_dir("task_file").string();
  try {
    const rltsc_sim::TaskInfo info = rltsc_sim::load_task_text(text, "fuzz.yaml", base_dir);
    rltsc_sim::describe_task(info);
    rltsc_sim::EnvironmentConfig config;
    config.task_info = std::make_shared<rltsc_sim::TaskInfo>(info);
    config.render = false;
    rltsc_sim::Environment env(config);
    rltsc_sim::TimeStep step = env.reset(1);
    for (int k = 0; k < 3 && !step.last(); ++k)
      step = env.step(std::vector<double>(env.spec().action_dim, 0.5));
  } catch (const std::invalid_argument&) {
  } catch (const std::runtime_error&) {
  }
  return 0;
}
