#include "rltsc_agent/replay_buffer.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "rltsc_sim/binary_io.h"
#include "rltsc_sim/pixel_layout.h"

namespace rltsc_agent {
namespace {

// Version 1 stored every slot; version 2 stores only the slots written so
// far (a run of 100k environment steps at action repeat 8 fills an eighth of
// a 100k-transition buffer, and a full pixel buffer is 2.1 GB). Both load.
constexpr char kMagicFullSlots[8] = {'R', 'L', 'T', 'S', 'C', 'R', 'B', '1'};
constexpr char kMagic[8] = {'R', 'L', 'T', 'S', 'C', 'R', 'B', '2'};

namespace bio = rltsc_sim::binary_io;

// A stored vector of `stored` slots of `per_slot` values each, read into one
// of `slots` slots (the rest zero): the sizes this buffer's shapes give it.
template <typename T>
std::vector<T> take_slots(std::istream& in, std::int64_t stored, std::int64_t slots, std::int64_t per_slot,
                          const std::string& path) {
  const std::string what = "replay buffer file '" + path + "'";
  const auto expected = static_cast<std::uint64_t>(stored * per_slot);
  std::vector<T> values = bio::take_vector<T>(in, what, expected);
  if (values.size() != expected) throw std::runtime_error(what + " has other shapes");
  values.resize(slots * per_slot);
  return values;
}

// The first `stored` slots of a vector of `per_slot` values a slot.
template <typename T>
void put_slots(std::ostream& out, const std::vector<T>& values, std::int64_t stored, std::int64_t per_slot) {
  bio::put<std::uint64_t>(out, stored * per_slot);
  out.write(reinterpret_cast<const char*>(values.data()), stored * per_slot * sizeof(T));
}

}  // namespace

ReplayBuffer::ReplayBuffer(int capacity, std::vector<int64_t> frame_shape, int state_dim, int action_dim,
                           int frame_stack)
    : slots_(capacity + capacity / 100 + frame_stack + 2),
      frame_shape_(std::move(frame_shape)),
      state_dim_(state_dim),
      action_dim_(action_dim),
      frame_stack_(frame_stack) {
  if (capacity < 2 || action_dim < 1 || frame_stack < 1) {
    throw std::invalid_argument("ReplayBuffer: capacity, action_dim and frame_stack must be positive");
  }
  frame_bytes_ = 1;
  for (int64_t d : frame_shape_) frame_bytes_ *= d;
  if (frame_shape_.empty()) frame_bytes_ = 0;
  frames_.resize(slots_ * frame_bytes_);
  states_.resize(slots_ * state_dim_);
  actions_.resize(slots_ * action_dim_);
  rewards_.resize(slots_);
  discounts_.resize(slots_);
  episode_start_.resize(slots_);
  has_next_.resize(slots_);
}

void ReplayBuffer::write_observation(const std::uint8_t* frame, const std::vector<double>& state,
                                     std::int64_t episode_start) {
  const std::int64_t s = slot(written_);
  if (frame_bytes_ > 0) {
    // The renderer's HWC -> CHW, once per frame.
    rltsc_sim::hwc_to_chw(frame, frame_shape_[1], frame_shape_[2], frame_shape_[0],
                          &frames_[s * frame_bytes_]);
  }
  if (static_cast<int>(state.size()) != state_dim_) {
    throw std::invalid_argument("ReplayBuffer: state has " + std::to_string(state.size()) +
                                " values, expected " + std::to_string(state_dim_));
  }
  for (int i = 0; i < state_dim_; ++i) states_[s * state_dim_ + i] = static_cast<float>(state[i]);
  episode_start_[s] = episode_start;
  has_next_[s] = 0;
  ++written_;
}

void ReplayBuffer::add_first(const std::uint8_t* frame, const std::vector<double>& state) {
  write_observation(frame, state, written_);
}

void ReplayBuffer::add_step(const std::vector<double>& action, double reward, double discount,
                            const std::uint8_t* frame, const std::vector<double>& state) {
  if (written_ == 0) throw std::logic_error("ReplayBuffer: add_step before add_first");
  if (static_cast<int>(action.size()) != action_dim_) {
    throw std::invalid_argument("ReplayBuffer: action has " + std::to_string(action.size()) +
                                " values, expected " + std::to_string(action_dim_));
  }
  const std::int64_t previous = slot(written_ - 1);
  for (int i = 0; i < action_dim_; ++i) actions_[previous * action_dim_ + i] = static_cast<float>(action[i]);
  rewards_[previous] = static_cast<float>(reward);
  discounts_[previous] = static_cast<float>(discount);
  write_observation(frame, state, episode_start_[previous]);
  has_next_[previous] = 1;
}

bool ReplayBuffer::sampleable(std::int64_t entry) const {
  const std::int64_t oldest = std::max<std::int64_t>(0, written_ - slots_);
  if (entry < oldest || entry + 1 >= written_ || !has_next_[slot(entry)]) return false;
  // Every frame of the stack must still be stored.
  const std::int64_t first_needed = std::max(episode_start_[slot(entry)], entry - (frame_stack_ - 1));
  return first_needed >= oldest;
}

std::int64_t ReplayBuffer::size() const {
  const std::int64_t stored = std::min(written_, slots_);
  return std::max<std::int64_t>(0, stored - 1);
}

void ReplayBuffer::copy_stack(std::int64_t entry, std::uint8_t* out) const {
  const std::int64_t start = episode_start_[slot(entry)];
  for (int k = 0; k < frame_stack_; ++k) {
    const std::int64_t source = std::max(start, entry - (frame_stack_ - 1) + k);
    std::memcpy(out + k * frame_bytes_, &frames_[slot(source) * frame_bytes_], frame_bytes_);
  }
}

torch::Tensor ReplayBuffer::stacked_frames(std::int64_t entry) const {
  torch::Tensor out =
      torch::empty({frame_shape_[0] * frame_stack_, frame_shape_[1], frame_shape_[2]}, torch::kUInt8);
  copy_stack(entry, out.data_ptr<std::uint8_t>());
  return out;
}

Batch ReplayBuffer::sample(int batch_size, std::mt19937_64& rng) const {
  if (size() < 1) throw std::logic_error("ReplayBuffer: sample from an empty buffer");
  const std::int64_t oldest = std::max<std::int64_t>(0, written_ - slots_);
  std::uniform_int_distribution<std::int64_t> pick(oldest, written_ - 2);
  Batch batch;
  batch.action = torch::empty({batch_size, action_dim_});
  batch.reward = torch::empty({batch_size, 1});
  batch.discount = torch::empty({batch_size, 1});
  const std::int64_t stack_bytes = frame_bytes_ * frame_stack_;
  if (frame_bytes_ > 0) {
    const int64_t c = frame_shape_[0] * frame_stack_;
    batch.obs = torch::empty({batch_size, c, frame_shape_[1], frame_shape_[2]}, torch::kUInt8);
    batch.next_obs = torch::empty_like(batch.obs);
  }
  if (state_dim_ > 0) {
    batch.state = torch::empty({batch_size, state_dim_});
    batch.next_state = torch::empty({batch_size, state_dim_});
  }
  for (int i = 0; i < batch_size; ++i) {
    std::int64_t entry;
    do entry = pick(rng);
    while (!sampleable(entry));  // rejects episode ends and stale stacks
    const std::int64_t s = slot(entry), n = slot(entry + 1);
    std::memcpy(batch.action.data_ptr<float>() + i * action_dim_, &actions_[s * action_dim_],
                action_dim_ * sizeof(float));
    batch.reward.data_ptr<float>()[i] = rewards_[s];
    batch.discount.data_ptr<float>()[i] = discounts_[s];
    if (frame_bytes_ > 0) {
      copy_stack(entry, batch.obs.data_ptr<std::uint8_t>() + i * stack_bytes);
      copy_stack(entry + 1, batch.next_obs.data_ptr<std::uint8_t>() + i * stack_bytes);
    }
    if (state_dim_ > 0) {
      std::memcpy(batch.state.data_ptr<float>() + i * state_dim_, &states_[s * state_dim_],
                  state_dim_ * sizeof(float));
      std::memcpy(batch.next_state.data_ptr<float>() + i * state_dim_, &states_[n * state_dim_],
                  state_dim_ * sizeof(float));
    }
  }
  return batch;
}

void ReplayBuffer::save(const std::string& path) const {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write replay buffer to '" + path + "'");
  out.write(kMagic, sizeof(kMagic));
  const std::int64_t header[5] = {slots_, frame_bytes_, state_dim_, action_dim_, frame_stack_};
  for (std::int64_t value : header) bio::put(out, value);
  bio::put(out, written_);
  // Slots fill in order from 0, and every one is in use once the buffer wraps.
  const std::int64_t stored = std::min(written_, slots_);
  put_slots(out, frames_, stored, frame_bytes_);
  put_slots(out, states_, stored, state_dim_);
  put_slots(out, actions_, stored, action_dim_);
  put_slots(out, rewards_, stored, 1);
  put_slots(out, discounts_, stored, 1);
  put_slots(out, episode_start_, stored, 1);
  put_slots(out, has_next_, stored, 1);
  out.close();  // the last buffered bytes: a full disk may refuse only these
  if (!out)
    throw std::runtime_error("writing replay buffer to '" + path + "' failed (disk full or not writable)");
}

void ReplayBuffer::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("replay buffer file '" + path + "' cannot be opened");
  char magic[8];
  in.read(magic, sizeof(magic));
  const bool full_slots = in && std::memcmp(magic, kMagicFullSlots, sizeof(magic)) == 0;
  if (!in || (!full_slots && std::memcmp(magic, kMagic, sizeof(kMagic)) != 0)) {
    throw std::runtime_error("'" + path + "' is not an RLTSC replay buffer");
  }
  std::int64_t header[5], written = 0;
  in.read(reinterpret_cast<char*>(header), sizeof(header));
  in.read(reinterpret_cast<char*>(&written), sizeof(written));
  const std::int64_t expected[5] = {slots_, frame_bytes_, state_dim_, action_dim_, frame_stack_};
  if (!in || std::memcmp(header, expected, sizeof(header)) != 0) {
    throw std::runtime_error("replay buffer file '" + path + "' was saved with other shapes");
  }
  if (written < 0) throw std::runtime_error("replay buffer file '" + path + "' is corrupt (written < 0)");
  const std::int64_t stored = full_slots ? slots_ : std::min(written, slots_);
  // Read everything before replacing anything: a bad file changes nothing.
  auto frames = take_slots<std::uint8_t>(in, stored, slots_, frame_bytes_, path);
  auto states = take_slots<float>(in, stored, slots_, state_dim_, path);
  auto actions = take_slots<float>(in, stored, slots_, action_dim_, path);
  auto rewards = take_slots<float>(in, stored, slots_, 1, path);
  auto discounts = take_slots<float>(in, stored, slots_, 1, path);
  auto starts = take_slots<std::int64_t>(in, stored, slots_, 1, path);
  auto has_next = take_slots<std::uint8_t>(in, stored, slots_, 1, path);
  frames_.swap(frames);
  states_.swap(states);
  actions_.swap(actions);
  rewards_.swap(rewards);
  discounts_.swap(discounts);
  episode_start_.swap(starts);
  has_next_.swap(has_next);
  written_ = written;
}

Batch concatenate(const std::vector<Batch>& parts) {
  if (parts.size() == 1) return parts.front();
  auto cat = [&](torch::Tensor Batch::*field) {
    std::vector<torch::Tensor> rows;
    for (const Batch& part : parts) {
      if ((part.*field).defined()) rows.push_back(part.*field);
    }
    return rows.empty() ? torch::Tensor() : torch::cat(rows);
  };
  Batch out;
  for (auto field : {&Batch::obs, &Batch::next_obs, &Batch::state, &Batch::next_state, &Batch::action,
                     &Batch::reward, &Batch::discount}) {
    out.*field = cat(field);
  }
  return out;
}

Batch sample_across(const std::vector<const ReplayBuffer*>& buffers, int batch_size, std::mt19937_64& rng) {
  if (buffers.size() == 1) return buffers.front()->sample(batch_size, rng);
  std::vector<double> sizes;
  for (const ReplayBuffer* buffer : buffers) sizes.push_back(static_cast<double>(buffer->size()));
  std::discrete_distribution<int> pick(sizes.begin(), sizes.end());
  std::vector<int> counts(buffers.size(), 0);
  for (int i = 0; i < batch_size; ++i) ++counts[pick(rng)];
  std::vector<Batch> parts;
  for (size_t b = 0; b < buffers.size(); ++b) {
    if (counts[b] > 0) parts.push_back(buffers[b]->sample(counts[b], rng));
  }
  return concatenate(parts);
}

}  // namespace rltsc_agent
