#include "rltsc_agent/augmentation.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "bf16_bits.h"

namespace rltsc_agent {

namespace {

// A uint8 pixel times a scale is always finite: its bf16 is rounded on the
// bits, which the compiler vectorises (a 128x9x84x84 NHWC view ~7 -> ~6.4
// ms against c10's per-value conversion). Float pixels (possibly NaN) keep
// c10's conversion.
template <typename Pixel, typename Out>
inline Out to_output(float value) {
  if constexpr (std::is_same_v<Pixel, std::uint8_t> && std::is_same_v<Out, c10::BFloat16>) {
    return c10::BFloat16(bf16_bits_of_finite(value), c10::BFloat16::from_bits());
  } else {
    return static_cast<Out>(value);
  }
}

// One sample [C, H, W] resampled at (y + dy, x + dx), positions clamped to the
// image (= replicate padding): rows blended first, then columns, each value
// times `scale`, stored as Out in NCHW or NHWC order. Row by row, all
// channels at once, so that an NHWC row is written in order. One shift per
// sample makes every access a contiguous run plus clamped edges, which the
// compiler vectorises (a gather per pixel cost ~3x more; tensor ops 4-7x).
template <typename Pixel, typename Out>
void shift_one_sample(const Pixel* image, Out* out, int64_t channels, int64_t height, int64_t width,
                      double dx, double dy, float scale, bool nhwc) {
  const double row_start = std::floor(dy), col_start = std::floor(dx);
  const float row_weight = static_cast<float>(dy - row_start);
  const float col_weight = static_cast<float>(dx - col_start);
  const int64_t row_offset = static_cast<int64_t>(row_start);
  const int64_t col_offset = static_cast<int64_t>(col_start);
  auto clamp = [](int64_t i, int64_t size) { return std::min(std::max(i, int64_t{0}), size - 1); };
  // ext[k] = the row blend at column clamp(k + col_offset), k = 0..width: the
  // columns the output's two taps read. Interior k read column k + offset.
  const int64_t first = std::min(std::max(-col_offset, int64_t{0}), width + 1);
  const int64_t last = std::max(std::min(width - col_offset, width + 1), first);  // [first, last) interior
  std::vector<float> ext(width + 1), row(channels * width);  // row: [C][W] of output row y
  for (int64_t y = 0; y < height; ++y) {
    const int64_t top_row = clamp(y + row_offset, height) * width;
    const int64_t bottom_row = clamp(y + row_offset + 1, height) * width;
    for (int64_t c = 0; c < channels; ++c) {
      const Pixel* top = image + c * height * width + top_row;
      const Pixel* bottom = image + c * height * width + bottom_row;
      const Pixel* top_at = top + col_offset;
      const Pixel* bottom_at = bottom + col_offset;
      for (int64_t k = first; k < last; ++k) {
        const float a = static_cast<float>(top_at[k]), b = static_cast<float>(bottom_at[k]);
        ext[k] = a + row_weight * (b - a);
      }
      const float left_edge = static_cast<float>(top[0]) +
                              row_weight * (static_cast<float>(bottom[0]) - static_cast<float>(top[0]));
      const float right_edge =
          static_cast<float>(top[width - 1]) +
          row_weight * (static_cast<float>(bottom[width - 1]) - static_cast<float>(top[width - 1]));
      for (int64_t k = 0; k < first; ++k) ext[k] = left_edge;
      for (int64_t k = last; k <= width; ++k) ext[k] = right_edge;
      float* out_row = row.data() + c * width;
      for (int64_t x = 0; x < width; ++x) {
        const float value = ext[x] + col_weight * (ext[x + 1] - ext[x]);
        out_row[x] = value * scale;
      }
    }
    if (nhwc) {
      Out* pixel = out + y * width * channels;
      for (int64_t x = 0; x < width; ++x) {
        for (int64_t c = 0; c < channels; ++c) *pixel++ = to_output<Pixel, Out>(row[c * width + x]);
      }
    } else {
      for (int64_t c = 0; c < channels; ++c) {
        Out* plane_row = out + (c * height + y) * width;
        for (int64_t x = 0; x < width; ++x) plane_row[x] = to_output<Pixel, Out>(row[c * width + x]);
      }
    }
  }
}

template <typename Pixel, typename Out>
void shift_batch_on_cpu(const torch::Tensor& images, const torch::Tensor& shifts, float scale, bool nhwc,
                        torch::Tensor& out) {
  const int64_t channels = images.size(1), height = images.size(2), width = images.size(3);
  const int64_t sample_size = channels * height * width;
  const Pixel* in = images.data_ptr<Pixel>();
  Out* result = out.data_ptr<Out>();
  const auto shift = shifts.accessor<double, 2>();
  at::parallel_for(0, images.size(0), 1, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      shift_one_sample(in + i * sample_size, result + i * sample_size, channels, height, width, shift[i][0],
                       shift[i][1], scale, nhwc);
    }
  });
}

template <typename Pixel>
void shift_batch_on_cpu(const torch::Tensor& images, const torch::Tensor& shifts, const InputFormat& format,
                        torch::Tensor& out) {
  const float scale = static_cast<float>(format.scale);
  if (format.dtype == torch::kBFloat16) {
    shift_batch_on_cpu<Pixel, c10::BFloat16>(images, shifts, scale, format.channels_last, out);
  } else {
    shift_batch_on_cpu<Pixel, float>(images, shifts, scale, format.channels_last, out);
  }
}

}  // namespace

torch::Tensor to_input_format(const torch::Tensor& values, const InputFormat& format) {
  torch::Tensor x = format.scale == 1.0 ? values : values.mul(format.scale);
  x = x.to(format.dtype);
  return format.channels_last ? x.contiguous(torch::MemoryFormat::ChannelsLast) : x;
}

torch::Tensor shift_images_with_tensor_ops(const torch::Tensor& images, const torch::Tensor& shifts) {
  // Bilinear sampling at (x + dx, y + dy) with positions clamped to the
  // image ("border"), which is what clamping each tap's index gives: one
  // grid_sampler call for the batch, so a GPU runs it in a few kernels.
  const int64_t batch = images.size(0), height = images.size(2), width = images.size(3);
  const auto options = torch::TensorOptions().dtype(torch::kFloat).device(images.device());
  const torch::Tensor s = shifts.to(options);
  const torch::Tensor cols =
      torch::arange(width, options).view({1, 1, width}) + s.select(1, 0).view({batch, 1, 1});
  const torch::Tensor rows =
      torch::arange(height, options).view({1, height, 1}) + s.select(1, 1).view({batch, 1, 1});
  // align_corners: pixel 0 -> -1, pixel size - 1 -> +1.
  const torch::Tensor grid =
      torch::stack({cols.mul(2.0 / std::max<int64_t>(width - 1, 1)).sub(1.0).expand({batch, height, width}),
                    rows.mul(2.0 / std::max<int64_t>(height - 1, 1)).sub(1.0).expand({batch, height, width})},
                   3);
  return torch::grid_sampler(images.to(torch::kFloat), grid, /*bilinear*/ 0, /*border*/ 1,
                             /*align_corners=*/true);
}

torch::Tensor shift_images(const torch::Tensor& images, const torch::Tensor& shifts, int pad) {
  return shift_images_as(images, shifts, pad, InputFormat{});
}

torch::Tensor shift_images_as(const torch::Tensor& images, const torch::Tensor& shifts, int pad,
                              const InputFormat& format) {
  TORCH_CHECK(format.dtype == torch::kFloat || format.dtype == torch::kBFloat16,
              "shift_images: the output must be float or bfloat16");
  TORCH_CHECK(images.dim() == 4, "shift_images: images must be [B, C, H, W]");
  TORCH_CHECK(shifts.sizes() == torch::IntArrayRef({images.size(0), 2}),
              "shift_images: shifts must be [B, 2]");
  if (pad == 0) return to_input_format(images.to(torch::kFloat), format);
  TORCH_CHECK(shifts.abs().max().item<double>() <= pad, "shift_images: shifts outside [-pad, pad]");
  // One shift per sample moves every pixel by the same amount, so bilinear
  // resampling of the padded image is a blend of two rows, then of two
  // columns; clamping the indices is the padding (no padded copy is made).
  if (!images.is_cpu()) return to_input_format(shift_images_with_tensor_ops(images, shifts), format);
  const torch::Tensor input =
      images.scalar_type() == torch::kByte ? images.contiguous() : images.to(torch::kFloat).contiguous();
  const torch::Tensor s = shifts.to(torch::kCPU, torch::kDouble).contiguous();
  torch::Tensor out = torch::empty(
      images.sizes(), images.options()
                          .dtype(format.dtype)
                          .memory_format(format.channels_last ? torch::MemoryFormat::ChannelsLast
                                                              : torch::MemoryFormat::Contiguous));
  if (input.scalar_type() == torch::kByte) {
    shift_batch_on_cpu<std::uint8_t>(input, s, format, out);
  } else {
    shift_batch_on_cpu<float>(input, s, format, out);
  }
  return out;
}

torch::Tensor draw_shifts(int64_t batch, int pad, bool subpixel, at::Generator& generator) {
  if (subpixel) return torch::rand({batch, 2}, generator).mul(2.0 * pad).sub(pad);
  return torch::randint(-pad, pad + 1, {batch, 2}, generator).to(torch::kFloat);
}

torch::Tensor random_shift(const torch::Tensor& images, int pad, bool subpixel, at::Generator& generator,
                           const InputFormat& format) {
  return shift_images_as(images, draw_shifts(images.size(0), pad, subpixel, generator), pad, format);
}

int core_parallel_threads() {
  std::vector<char> ran(static_cast<size_t>(std::max(at::get_num_threads(), 1)), 0);
  // One chunk per thread: each records the thread that ran it.
  at::parallel_for(0, static_cast<int64_t>(ran.size()), 1,
                   [&](int64_t, int64_t) { ran[at::get_thread_num()] = 1; });
  return static_cast<int>(std::count(ran.begin(), ran.end(), 1));
}

}  // namespace rltsc_agent
