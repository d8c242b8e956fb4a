#include "rltsc_agent/augmentation.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace rltsc_agent {

namespace {

// Resamples `image` along `dim` at positions offset + 0, 1, ..., size - 1
// (in pixels; positions outside the image take the edge value, as
// replicate padding would): the 1-D half of a separable bilinear shift.
torch::Tensor shift_along(const torch::Tensor& image, int64_t dim, double offset) {
  const int64_t size = image.size(dim);
  const double start = std::floor(offset), weight = offset - start;
  const int64_t taps = weight == 0.0 ? size : size + 1;
  const torch::Tensor index =
      (torch::arange(taps, torch::TensorOptions().dtype(torch::kLong).device(image.device())) +
       static_cast<int64_t>(start))
          .clamp(0, size - 1);
  const torch::Tensor window = image.index_select(dim, index).to(torch::kFloat);
  if (weight == 0.0) return window;
  return window.narrow(dim, 0, size).lerp(window.narrow(dim, 1, size), weight);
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
        for (int64_t c = 0; c < channels; ++c) *pixel++ = static_cast<Out>(row[c * width + x]);
      }
    } else {
      for (int64_t c = 0; c < channels; ++c) {
        Out* plane_row = out + (c * height + y) * width;
        for (int64_t x = 0; x < width; ++x) plane_row[x] = static_cast<Out>(row[c * width + x]);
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

torch::Tensor in_format(const torch::Tensor& values, const InputFormat& format) {
  torch::Tensor x = format.scale == 1.0 ? values : values.mul(format.scale);
  x = x.to(format.dtype);
  return format.channels_last ? x.contiguous(torch::MemoryFormat::ChannelsLast) : x;
}

}  // namespace

torch::Tensor shift_images_with_tensor_ops(const torch::Tensor& images, const torch::Tensor& shifts) {
  const torch::Tensor s = shifts.to(torch::kCPU, torch::kDouble).contiguous();
  const auto shift = s.accessor<double, 2>();
  torch::Tensor out = torch::empty(images.sizes(), images.options().dtype(torch::kFloat));
  for (int64_t i = 0; i < images.size(0); ++i) {
    const torch::Tensor rows = shift_along(images[i], 1, shift[i][1]);
    out[i].copy_(shift_along(rows, 2, shift[i][0]));
  }
  return out;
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
  if (pad == 0) return in_format(images.to(torch::kFloat), format);
  TORCH_CHECK(shifts.abs().max().item<double>() <= pad, "shift_images: shifts outside [-pad, pad]");
  // One shift per sample moves every pixel by the same amount, so bilinear
  // resampling of the padded image is a blend of two rows, then of two
  // columns; clamping the indices is the padding (no padded copy is made).
  if (!images.is_cpu()) return in_format(shift_images_with_tensor_ops(images, shifts), format);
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

}  // namespace rltsc_agent
