#include "rltsc_agent/environment_source.h"

#include <cstring>

namespace rltsc_agent {

rltsc_sim::EnvironmentState EnvironmentSource::save_state() const {
  throw std::logic_error("environment source '" + name() + "' cannot save its state");
}

void EnvironmentSource::restore_state(const rltsc_sim::EnvironmentState&) {
  throw std::logic_error("environment source '" + name() + "' cannot restore a state");
}

void FrameStack::start(const rltsc_sim::Image& first) { frames_.assign(depth_, first); }

void FrameStack::push(const rltsc_sim::Image& frame) {
  if (frames_.empty()) return start(frame);
  frames_.pop_front();
  frames_.push_back(frame);
}

void FrameStack::assign(const std::deque<rltsc_sim::Image>& frames) {
  if (static_cast<int>(frames.size()) != depth_) {
    throw std::invalid_argument("frame stack of " + std::to_string(frames.size()) + " frames, expected " +
                                std::to_string(depth_));
  }
  frames_ = frames;
}

torch::Tensor FrameStack::observation() const {
  if (frames_.empty()) throw std::logic_error("FrameStack::observation before any frame");
  const int h = frames_.front().height, w = frames_.front().width;
  torch::Tensor out = torch::empty({3 * depth_, h, w}, torch::kUInt8);
  for (int i = 0; i < depth_; ++i) {
    const rltsc_sim::Image& frame = frames_[i];
    if (frame.width != w || frame.height != h)
      throw std::invalid_argument("frames of different sizes in a stack");
    // HWC -> CHW for this frame's three channels.
    out.narrow(0, 3 * i, 3)
        .copy_(torch::from_blob(const_cast<std::uint8_t*>(frame.rgb.data()), {h, w, 3}, torch::kUInt8)
                   .permute({2, 0, 1}));
  }
  return out;
}

}  // namespace rltsc_agent
