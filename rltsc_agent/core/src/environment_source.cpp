#include "rltsc_agent/environment_source.h"

#include <cstring>

#include "rltsc_sim/pixel_layout.h"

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
    rltsc_sim::hwc_to_chw(frame.rgb.data(), h, w, 3, out.data_ptr<std::uint8_t>() + 3 * i * h * w);
  }
  return out;
}

}  // namespace rltsc_agent
