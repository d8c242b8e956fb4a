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
// image (= replicate padding): rows blended first, then columns. Written as
// plain loops because on a CPU the equivalent tensor ops (a gather and a lerp
// per axis, per sample) cost 4-7x more (20-45 ms vs 6 ms per 128-sample view).
template <typename Pixel>
void shift_one_sample(const Pixel* image, float* out, int64_t channels, int64_t height, int64_t width,
                      double dx, double dy) {
  const double row_start = std::floor(dy), col_start = std::floor(dx);
  const float row_weight = static_cast<float>(dy - row_start);
  const float col_weight = static_cast<float>(dx - col_start);
  const int64_t row_offset = static_cast<int64_t>(row_start);
  const int64_t col_offset = static_cast<int64_t>(col_start);
  auto clamp = [](int64_t i, int64_t size) { return std::min(std::max(i, int64_t{0}), size - 1); };
  std::vector<int64_t> left(width), right(width);
  for (int64_t x = 0; x < width; ++x) {
    left[x] = clamp(x + col_offset, width);
    right[x] = clamp(x + col_offset + 1, width);
  }
  std::vector<float> blended_row(width);
  for (int64_t c = 0; c < channels; ++c) {
    const Pixel* plane = image + c * height * width;
    for (int64_t y = 0; y < height; ++y) {
      const Pixel* top = plane + clamp(y + row_offset, height) * width;
      const Pixel* bottom = plane + clamp(y + row_offset + 1, height) * width;
      for (int64_t x = 0; x < width; ++x) {
        const float a = static_cast<float>(top[x]), b = static_cast<float>(bottom[x]);
        blended_row[x] = a + row_weight * (b - a);
      }
      float* out_row = out + (c * height + y) * width;
      for (int64_t x = 0; x < width; ++x) {
        const float a = blended_row[left[x]], b = blended_row[right[x]];
        out_row[x] = a + col_weight * (b - a);
      }
    }
  }
}

template <typename Pixel>
void shift_batch_on_cpu(const torch::Tensor& images, const torch::Tensor& shifts, torch::Tensor& out) {
  const int64_t channels = images.size(1), height = images.size(2), width = images.size(3);
  const int64_t sample_size = channels * height * width;
  const Pixel* in = images.data_ptr<Pixel>();
  float* result = out.data_ptr<float>();
  const auto shift = shifts.accessor<double, 2>();
  at::parallel_for(0, images.size(0), 1, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      shift_one_sample(in + i * sample_size, result + i * sample_size, channels, height, width, shift[i][0],
                       shift[i][1]);
    }
  });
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
  TORCH_CHECK(images.dim() == 4, "shift_images: images must be [B, C, H, W]");
  TORCH_CHECK(shifts.sizes() == torch::IntArrayRef({images.size(0), 2}),
              "shift_images: shifts must be [B, 2]");
  if (pad == 0) return images.to(torch::kFloat);
  TORCH_CHECK(shifts.abs().max().item<double>() <= pad, "shift_images: shifts outside [-pad, pad]");
  // One shift per sample moves every pixel by the same amount, so bilinear
  // resampling of the padded image is a blend of two rows, then of two
  // columns; clamping the indices is the padding (no padded copy is made).
  if (!images.is_cpu()) return shift_images_with_tensor_ops(images, shifts);
  const torch::Tensor input =
      images.scalar_type() == torch::kByte ? images.contiguous() : images.to(torch::kFloat).contiguous();
  const torch::Tensor s = shifts.to(torch::kCPU, torch::kDouble).contiguous();
  torch::Tensor out = torch::empty(images.sizes(), images.options().dtype(torch::kFloat));
  if (input.scalar_type() == torch::kByte) {
    shift_batch_on_cpu<std::uint8_t>(input, s, out);
  } else {
    shift_batch_on_cpu<float>(input, s, out);
  }
  return out;
}

torch::Tensor draw_shifts(int64_t batch, int pad, bool subpixel, at::Generator& generator) {
  if (subpixel) return torch::rand({batch, 2}, generator).mul(2.0 * pad).sub(pad);
  return torch::randint(-pad, pad + 1, {batch, 2}, generator).to(torch::kFloat);
}

torch::Tensor random_shift(const torch::Tensor& images, int pad, bool subpixel, at::Generator& generator) {
  return shift_images(images, draw_shifts(images.size(0), pad, subpixel, generator), pad);
}

}  // namespace rltsc_agent
