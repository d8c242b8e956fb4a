#pragma once

#include <torch/torch.h>

namespace rltsc_agent {

/// Shifts each image of a batch by its own (dx, dy) pixels: replicate-pad by
/// `pad`, then resample the original-sized window with bilinear weights (each
/// output pixel a weighted mean of its 4 nearest input pixels). All channels
/// of a sample (the stacked frames) share its shift.
/// images: [B, C, H, W] (any dtype; computed in float); shifts: [B, 2]
/// float (dx, dy) in [-pad, pad]. Returns float [B, C, H, W] on images' device.
torch::Tensor shift_images(const torch::Tensor& images, const torch::Tensor& shifts, int pad);

/// How an encoder wants its input: pixel values times `scale`, as `dtype`,
/// NCHW or NHWC (`channels_last`) in memory.
struct InputFormat {
  double scale = 1.0;
  torch::ScalarType dtype = torch::kFloat;
  bool channels_last = false;
};

/// `values` (float) in `format`: times the scale, cast, laid out.
torch::Tensor to_input_format(const torch::Tensor& values, const InputFormat& format);

/// shift_images written straight in `format`: on a CPU the resampling, the
/// scale, the cast and the layout are one pass over the batch instead of
/// four. Equal, value for value, to shift_images followed by
/// `.mul(scale).to(dtype)` and the layout copy.
torch::Tensor shift_images_as(const torch::Tensor& images, const torch::Tensor& shifts, int pad,
                              const InputFormat& format);

/// The same resampling as shift_images for shifts within the padding, built
/// from tensor ops (one bilinear grid sample over the batch, positions
/// clamped to the image): what runs on a GPU; on a CPU shift_images uses
/// plain loops instead, tested against this.
torch::Tensor shift_images_with_tensor_ops(const torch::Tensor& images, const torch::Tensor& shifts);

/// Draws one shift per sample, uniform in [-pad, pad] (continuous if
/// `subpixel`, integers otherwise: DrQ's crop), from `generator` on the CPU
/// so that results do not depend on the device. Returns [B, 2].
torch::Tensor draw_shifts(int64_t batch, int pad, bool subpixel, at::Generator& generator);

/// draw_shifts + shift_images (shift_images_as with a format).
torch::Tensor random_shift(const torch::Tensor& images, int pad, bool subpixel, at::Generator& generator,
                           const InputFormat& format = {});

/// How many threads this library's own at::parallel_for loops (the shift
/// kernel, the fc weight reorder) run on: torch::get_num_threads() when it
/// was built with OpenMP, 1 when not (ATen's loop is inline and runs
/// serially without it, whatever the thread setting says).
int core_parallel_threads();

}  // namespace rltsc_agent
