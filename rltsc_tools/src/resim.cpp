// rltsc_resim: re-simulates recorded episodes from their bags and checks
// that rewards, discounts, end markers and camera frames match exactly.
//   rltsc_resim [--task FILE.yaml ...] BAG [BAG ...]
// --task: the task file of episodes whose task was loaded from a file (the
// bag records its name); registered tasks need none.
// Per episode: the first step that differs, if any (a camera frame missing
// from a recording made with images counts). Exit status 0: every
// recorded step matches; 2: something differs; 1: a bag cannot be used
// (missing, truncated, another schema, no episodes).

#include <cstdio>
#include <map>

#include "rltsc_sim/task_file.h"
#include "rltsc_tools/recording.h"
#include "rltsc_tools/resimulation.h"

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help") {
    std::fprintf(stderr, "usage: rltsc_resim [--task FILE.yaml ...] BAG [BAG ...]\n");
    return argc < 2 ? 1 : 0;
  }
  rltsc_tools::Recording recording;
  std::map<std::string, std::string> task_files;  // name -> file
  try {
    for (int i = 1; i < argc; ++i) {
      if (std::string(argv[i]) == "--task") {
        if (i + 1 >= argc) throw std::invalid_argument("--task needs a task file");
        const std::string file = argv[++i];
        task_files[rltsc_sim::load_task_file(file).name] = file;
        continue;
      }
      rltsc_tools::read_bag(argv[i], recording);
    }
  } catch (const std::exception& error) {
    std::fprintf(stderr, "rltsc_resim: %s\n", error.what());
    return 1;
  }
  int differing = 0;
  std::size_t total_steps = 0;
  std::printf("%-8s %-18s %6s %7s %10s  %s\n", "episode", "task", "steps", "frames", "return",
              "re-simulation");
  for (const auto& [key, episode] : recording.episodes) {
    const long id = static_cast<long>(key.episode_id);
    if (!episode.has_start()) {
      std::printf("%-8ld %-18s %6zu %7s %10s  skipped: its start is not in these bags (%s)\n", id, "?",
                  episode.steps.size(), "-", "-", key.text().c_str());
      continue;
    }
    rltsc_tools::Verdict v;
    try {
      v = rltsc_tools::resimulate(episode, recording, task_files);
    } catch (const std::exception& error) {
      v.first_difference = std::string("cannot re-simulate: ") + error.what();
    }
    total_steps += v.steps;
    if (v.first_difference) ++differing;
    std::printf("%-8ld %-18s %6zu %7zu %10.3f  %s%s  [%s]\n", id, episode.start.task.c_str(), v.steps,
                v.frames_compared, v.recorded_return,
                v.first_difference ? ("DIFFERS at " + *v.first_difference).c_str() : "matches",
                v.complete ? "" : " (episode incomplete in the recording)", key.text().c_str());
  }
  std::printf("%zu episodes, %zu steps re-simulated, %d differ\n", recording.episodes.size(), total_steps,
              differing);
  return differing > 0 ? 2 : 0;
}
