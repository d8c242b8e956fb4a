#include "rltsc_agent/update_sections.h"

#include <ATen/record_function.h>

#include <algorithm>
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

}  // namespace rltsc_agent
