// Settings from bytes, parsed the way rltsc_train and rltsc_sweep parse
// them: bit 0 of the first byte picks key=value lines (the command line's
// overrides, through resolve_config and its validation) or a YAML file (a
// run's config.yaml or a protocol's settings, through apply_yaml_file and
// the same validation).

#include <cstdlib>
#include <sstream>

#include "rltsc_agent/config.h"
#include "scratch.h"

namespace {

using namespace rltsc_agent;
namespace fs = std::filesystem;

void write_seed(const fs::path& path, std::uint8_t tag, const std::string& text) {
  std::vector<std::uint8_t> seed{tag};
  seed.insert(seed.end(), text.begin(), text.end());
  rltsc_fuzz::write_file(path, seed.data(), seed.size());
}

void write_seeds(const fs::path& dir) {
  fs::create_directories(dir);
  write_seed(dir / "overrides_rltsc", 0,
             "mode=rltsc\ntask=walker_walk\nbatch_size=128\nseed=3\ntsc.target_encoders=ema_copy\n"
             "aug.pad=8\nbf16=auto\nactor_head=own");
  write_seed(dir / "overrides_state", 0, "mode=sac_state\nenv_steps=2000\neval_every=1000\naction_repeat=1");
  write_seed(dir / "run_config.yaml", 1, to_yaml(resolve_config(default_config_dir(), {"mode=curl"})));
  for (const fs::path folder : {fs::path(default_config_dir()), fs::path(default_config_dir()) / "modes",
                                fs::path(default_config_dir()) / "tasks"}) {
    for (const auto& entry : fs::directory_iterator(folder)) {
      if (entry.path().extension() != ".yaml") continue;
      std::ifstream in(entry.path());
      std::stringstream text;
      text << in.rdbuf();
      write_seed(dir / (folder.filename().string() + "_" + entry.path().filename().string()), 1, text.str());
    }
  }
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
  if (size < 1) return 0;
  static const ResolvedConfig defaults = resolve_config(default_config_dir(), {});
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    if (data[0] % 2 == 0) {
      std::vector<std::string> overrides;
      std::istringstream lines(text);
      for (std::string line; std::getline(lines, line);) overrides.push_back(line);
      const ResolvedConfig config = resolve_config(default_config_dir(), overrides);
      to_yaml(config);
    } else {
      static const fs::path path = rltsc_fuzz::scratch_dir("config") / "config.yaml";
      rltsc_fuzz::write_file(path, data + 1, size - 1);
      ResolvedConfig config = defaults;
      apply_yaml_file(config, path.string());
      config.agent.validate();
      config.train.validate();
      to_yaml(config);
    }
  } catch (const std::invalid_argument&) {
    // rltsc_train: "error: ..." and exit status 2
  } catch (const std::runtime_error&) {
  }
  return 0;
}
