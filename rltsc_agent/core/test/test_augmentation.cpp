#include <gtest/gtest.h>

#include "rltsc_agent/augmentation.h"

namespace rltsc_agent {
namespace {

torch::Tensor ramp_images(int64_t batch) {
  return torch::arange(batch * 6 * 10 * 12, torch::kFloat).reshape({batch, 6, 10, 12}).remainder(251);
}

// The library's own parallel loops use the threads torch is given (built
// without OpenMP they would run on one, silently).
TEST(Augmentation, TheLibrarysParallelLoopsUseEveryThread) {
  const int before = torch::get_num_threads();
  torch::set_num_threads(2);
  EXPECT_EQ(core_parallel_threads(), 2);
  torch::set_num_threads(1);
  EXPECT_EQ(core_parallel_threads(), 1);
  torch::set_num_threads(before);
}

TEST(Augmentation, ZeroShiftIsIdentity) {
  const torch::Tensor x = ramp_images(3);
  const torch::Tensor y = shift_images(x, torch::zeros({3, 2}), 4);
  EXPECT_TRUE(torch::allclose(y, x, 1e-4, 1e-4));
}

TEST(Augmentation, IntegerShiftIsCropOfPaddedImage) {
  const torch::Tensor x = ramp_images(2);
  const torch::Tensor shifts = torch::tensor({{2.0f, -3.0f}, {-4.0f, 4.0f}});
  const torch::Tensor y = shift_images(x, shifts, 4);
  const torch::Tensor padded = torch::replication_pad2d(x, {4, 4, 4, 4});
  // Output (i, j) = padded(i + 4 + dy, j + 4 + dx).
  EXPECT_TRUE(torch::allclose(y[0], padded[0].slice(1, 1, 11).slice(2, 6, 18), 1e-4, 1e-3));
  EXPECT_TRUE(torch::allclose(y[1], padded[1].slice(1, 8, 18).slice(2, 0, 12), 1e-4, 1e-3));
}

TEST(Augmentation, HalfPixelShiftIsMeanOfNeighbours) {
  const torch::Tensor x = ramp_images(1);
  const torch::Tensor y = shift_images(x, torch::tensor({{0.5f, 0.0f}}), 4);
  // Interior columns: mean of column j and j + 1.
  const torch::Tensor expected = 0.5 * (x.slice(3, 0, 11) + x.slice(3, 1, 12));
  EXPECT_TRUE(torch::allclose(y.slice(3, 0, 11), expected, 1e-4, 1e-3));
  const torch::Tensor both = shift_images(x, torch::tensor({{0.5f, 0.5f}}), 4);
  const torch::Tensor four = 0.25 * (x.slice(2, 0, 9).slice(3, 0, 11) + x.slice(2, 1, 10).slice(3, 0, 11) +
                                     x.slice(2, 0, 9).slice(3, 1, 12) + x.slice(2, 1, 10).slice(3, 1, 12));
  EXPECT_TRUE(torch::allclose(both.slice(2, 0, 9).slice(3, 0, 11), four, 1e-4, 1e-3));
}

// Independent reference: libtorch's general bilinear grid sampler over the
// replicate-padded image (align_corners: index 0 -> -1, last index -> +1).
torch::Tensor grid_sampler_reference(const torch::Tensor& x, const torch::Tensor& shifts, int pad) {
  const int64_t b = x.size(0), h = x.size(2), w = x.size(3), hp = h + 2 * pad, wp = w + 2 * pad;
  const torch::Tensor padded = torch::replication_pad2d(x, {pad, pad, pad, pad});
  const torch::Tensor cols =
      torch::arange(w, torch::kFloat).add(pad).view({1, 1, w}) + shifts.select(1, 0).view({b, 1, 1});
  const torch::Tensor rows =
      torch::arange(h, torch::kFloat).add(pad).view({1, h, 1}) + shifts.select(1, 1).view({b, 1, 1});
  const torch::Tensor grid = torch::stack({cols.mul(2.0 / (wp - 1)).sub(1.0).expand({b, h, w}),
                                           rows.mul(2.0 / (hp - 1)).sub(1.0).expand({b, h, w})},
                                          3);
  return torch::grid_sampler(padded, grid, 0, 1, true);
}

TEST(Augmentation, MatchesGeneralBilinearSampler) {
  const torch::Tensor x = ramp_images(6);
  const torch::Tensor shifts = torch::tensor(
      {{0.3f, -1.7f}, {-4.0f, 4.0f}, {3.99f, -3.99f}, {-2.25f, 0.0f}, {4.0f, 2.5f}, {-0.5f, -4.0f}});
  const torch::Tensor y = shift_images(x, shifts, 4);
  EXPECT_TRUE(torch::allclose(y, grid_sampler_reference(x, shifts, 4), 1e-4, 1e-3));
}

TEST(Augmentation, PixelLoopsMatchTensorOpsForBytesAndFloats) {
  auto generator = at::detail::createCPUGenerator(7);
  const torch::Tensor bytes = torch::randint(0, 256, {5, 9, 84, 84}, generator, torch::kByte);
  const torch::Tensor shifts = draw_shifts(5, 4, true, generator);
  const torch::Tensor from_bytes = shift_images(bytes, shifts, 4);
  EXPECT_EQ(from_bytes.scalar_type(), torch::kFloat);
  // The grid sampler rounds its positions in float: within 0.02 of a grey level.
  EXPECT_LT((from_bytes - shift_images_with_tensor_ops(bytes, shifts)).abs().max().item<float>(), 0.02f);
  EXPECT_TRUE(torch::allclose(from_bytes, shift_images(bytes.to(torch::kFloat), shifts, 4), 1e-5, 1e-4));
  // A non-contiguous view reads the same pixels as its contiguous copy.
  const torch::Tensor strided = bytes.transpose(2, 3);
  EXPECT_TRUE(torch::equal(shift_images(strided, shifts, 4), shift_images(strided.contiguous(), shifts, 4)));
  EXPECT_LT((shift_images_with_tensor_ops(strided, shifts) - shift_images(strided, shifts, 4))
                .abs()
                .max()
                .item<float>(),
            0.02f);
}

// The one-pass shift into an encoder's format is the shift, then the scale,
// the cast and the layout copy, to the bit, for every combination.
TEST(Augmentation, ShiftInAnInputFormatEqualsShiftThenConvert) {
  auto generator = at::detail::createCPUGenerator(8);
  const torch::Tensor bytes = torch::randint(0, 256, {4, 9, 84, 84}, generator, torch::kByte);
  const torch::Tensor shifts = draw_shifts(4, 4, true, generator);
  const torch::Tensor plain = shift_images(bytes, shifts, 4);
  for (const auto dtype : {torch::kFloat, torch::kBFloat16}) {
    for (const bool nhwc : {false, true}) {
      const InputFormat format{1.0 / 255.0, dtype, nhwc};
      const torch::Tensor direct = shift_images_as(bytes, shifts, 4, format);
      EXPECT_EQ(direct.scalar_type(), dtype);
      EXPECT_EQ(direct.is_contiguous(torch::MemoryFormat::ChannelsLast), nhwc);
      EXPECT_EQ(direct.sizes(), bytes.sizes());
      const torch::Tensor expected = plain.mul(1.0 / 255.0).to(dtype);
      EXPECT_TRUE(torch::equal(direct, expected)) << "dtype " << dtype << " nhwc " << nhwc;
    }
  }
  // Without padding there is no shift: only the conversion.
  const InputFormat nhwc_bf16{1.0 / 255.0, torch::kBFloat16, true};
  const torch::Tensor unshifted = shift_images_as(bytes, shifts, 0, nhwc_bf16);
  EXPECT_TRUE(torch::equal(unshifted, bytes.to(torch::kFloat).mul(1.0 / 255.0).to(torch::kBFloat16)));
  EXPECT_TRUE(unshifted.is_contiguous(torch::MemoryFormat::ChannelsLast));
  EXPECT_THROW(shift_images_as(bytes, shifts, 4, InputFormat{1.0, torch::kHalf, false}), c10::Error);
}

TEST(Augmentation, TensorOpsMatchGeneralBilinearSampler) {
  const torch::Tensor x = ramp_images(3);
  const torch::Tensor shifts = torch::tensor({{0.3f, -1.7f}, {-4.0f, 4.0f}, {2.5f, 0.0f}});
  EXPECT_TRUE(torch::allclose(shift_images_with_tensor_ops(x, shifts), grid_sampler_reference(x, shifts, 4),
                              1e-4, 1e-3));
}

TEST(Augmentation, RefusesShiftsBeyondThePadding) {
  EXPECT_THROW(shift_images(ramp_images(1), torch::tensor({{4.5f, 0.0f}}), 4), c10::Error);
}

TEST(Augmentation, SameShiftForEveryStackedFrame) {
  // Three identical frames stay identical after a random shift.
  const torch::Tensor frame = ramp_images(4).slice(1, 0, 3);
  const torch::Tensor stacked = torch::cat({frame, frame, frame}, 1);
  auto generator = at::detail::createCPUGenerator(3);
  const torch::Tensor y = random_shift(stacked, 4, true, generator);
  EXPECT_TRUE(torch::equal(y.slice(1, 0, 3), y.slice(1, 3, 6)));
  EXPECT_TRUE(torch::equal(y.slice(1, 0, 3), y.slice(1, 6, 9)));
  EXPECT_FALSE(torch::allclose(y, stacked.to(torch::kFloat)));
}

TEST(Augmentation, ShiftDraws) {
  auto generator = at::detail::createCPUGenerator(1);
  const torch::Tensor continuous = draw_shifts(2000, 4, true, generator);
  EXPECT_LE(continuous.abs().max().item<float>(), 4.0f);
  EXPECT_GT(continuous.abs().max().item<float>(), 3.9f);
  EXPECT_FALSE(torch::equal(continuous, continuous.round()));
  const torch::Tensor integer = draw_shifts(2000, 4, false, generator);
  EXPECT_TRUE(torch::equal(integer, integer.round()));
  EXPECT_EQ(integer.max().item<float>(), 4.0f);
  EXPECT_EQ(integer.min().item<float>(), -4.0f);
}

}  // namespace
}  // namespace rltsc_agent
