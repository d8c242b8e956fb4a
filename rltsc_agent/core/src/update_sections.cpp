#include "rltsc_agent/update_sections.h"

#include <ATen/record_function.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <utility>

namespace rltsc_agent {

namespace {

thread_local SectionTimer* active_timer = nullptr;

std::unique_ptr<at::ObserverContext> on_enter(const at::RecordFunction& scope) {
  if (active_timer != nullptr) active_timer->enter(scope.name());
  return nullptr;
}

void on_leave(const at::RecordFunction&, at::ObserverContext*) {
  if (active_timer != nullptr) active_timer->leave();
}

}  // namespace

SectionTimer::SectionTimer(std::function<void()> wait) : wait_(std::move(wait)) {
  if (active_timer != nullptr) throw std::logic_error("SectionTimer: this thread already has one");
  active_timer = this;
  callback_ = at::addThreadLocalCallback(
      at::RecordFunctionCallback(on_enter, on_leave).scopes({at::RecordScope::USER_SCOPE}));
}

SectionTimer::~SectionTimer() {
  at::removeCallback(callback_);
  active_timer = nullptr;
}

void SectionTimer::enter(const char* name) {
  const int depth = static_cast<int>(open_.size());
  auto found = std::find_if(sections_.begin(), sections_.end(),
                            [&](const Section& s) { return s.name == name && s.depth == depth; });
  if (found == sections_.end()) {
    sections_.push_back(Section{name, depth});
    found = sections_.end() - 1;
  }
  if (wait_) wait_();
  open_.push_back(Open{static_cast<size_t>(found - sections_.begin()), std::chrono::steady_clock::now(), 0});
}

void SectionTimer::leave() {
  if (open_.empty()) return;  // a scope entered before this timer started
  if (wait_) wait_();
  const Open open = open_.back();
  open_.pop_back();
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - open.start).count();
  Section& section = sections_[open.section];
  ++section.calls;
  section.total_s += total;
  section.self_s += total - open.nested_s;
  if (!open_.empty()) open_.back().nested_s += total;
}

std::string SectionTimer::table(double wall_s, double per, double scale, const std::string& heading,
                                const std::string& indent) const {
  std::string out;
  char line[256];
  auto add = [&](const char* format, auto... values) {
    std::snprintf(line, sizeof line, format, values...);
    out += indent + line + "\n";
  };
  const double unit = scale / per;
  const double wall = wall_s > 0 ? wall_s : 1;
  add("%-30s %9s %9s %7s %7s", heading.c_str(), "self", "total", "share", "calls");
  double top_level = 0;
  for (const Section& s : sections_) {
    if (s.depth == 0) top_level += s.total_s;
    const std::string name = std::string(2 * s.depth, ' ') + s.name;
    // Calls an update (0.50: every second one), or plain counts.
    add(per == 1 ? "%-30s %9.1f %9.1f %6.1f%% %7.0f" : "%-30s %9.1f %9.1f %6.1f%% %7.2f", name.c_str(),
        s.self_s * unit, s.total_s * unit, 100 * s.self_s / wall, s.calls / per);
  }
  add("%-30s %9.1f %9s %6.1f%%", "outside the parts", (wall_s - top_level) * unit, "",
      100 * (wall_s - top_level) / wall);
  add("%-30s %9s %9.1f", "all", "", wall_s * unit);
  return out;
}

}  // namespace rltsc_agent
