#include "rltsc_agent/conv_weight_grad.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define RLTSC_WEIGHT_GRAD_KERNEL 1
#define RLTSC_AVX512_BF16 __attribute__((target("avx512f,avx512bw,avx512bf16")))
#endif

namespace rltsc_agent {
namespace {

constexpr int64_t kFilters = 32;  // the accumulators of a column: two 16-lane fp32 vectors
constexpr int64_t kRowBlock = 3;  // output rows each tap reads in turn: their maps stay in L1

bool is_nhwc_bf16(const torch::Tensor& t) {
  return t.dim() == 4 && t.is_cpu() && t.scalar_type() == torch::kBFloat16 &&
         t.is_contiguous(torch::MemoryFormat::ChannelsLast);
}

// Input channels a pass takes at once (accumulators: twice that many).
int64_t tile_width(int64_t channels) { return channels % 8 == 0 ? 8 : channels; }

// This thread's sums: each of parallel_for's chunks runs on its own thread,
// and one run inline (inside another parallel region) is the only chunk.
int64_t slot(int threads) { return std::min<int64_t>(std::max(0, at::get_thread_num()), threads - 1); }

int64_t out_size(int64_t size, int64_t kernel, int64_t stride, int64_t padding) {
  return (size + 2 * padding - kernel) / stride + 1;
}

#ifdef RLTSC_WEIGHT_GRAD_KERNEL

bool cpu_runs_kernel() {
  static const bool supported = __builtin_cpu_supports("avx512bf16");
  return supported;
}

// vpermt2w's indices that interleave two vectors of 32 values (a's at 0-31,
// b's at 32-63): the first 16 pairs, and the last 16.
struct PairIndex {
  alignas(64) std::uint16_t low[32]{};
  alignas(64) std::uint16_t high[32]{};
};

constexpr PairIndex make_pair_index() {
  PairIndex index;
  for (int i = 0; i < 16; ++i) {
    index.low[2 * i] = i, index.low[2 * i + 1] = 32 + i;
    index.high[2 * i] = 16 + i, index.high[2 * i + 1] = 48 + i;
  }
  return index;
}

constexpr PairIndex kPairIndex = make_pair_index();

// out[i] = a[i] | b[i] << 16: the pair (image 2m, image 2m+1) of each value;
// b null (an odd batch's last image) pairs with zero.
RLTSC_AVX512_BF16 void interleave(const std::uint16_t* a, const std::uint16_t* b, std::uint32_t* out,
                                  int64_t count) {
  const __m512i low = _mm512_load_si512(kPairIndex.low), high = _mm512_load_si512(kPairIndex.high);
  int64_t i = 0;
  for (; i + 32 <= count; i += 32) {
    const __m512i first = _mm512_loadu_si512(a + i);
    const __m512i second = b ? _mm512_loadu_si512(b + i) : _mm512_setzero_si512();
    _mm512_storeu_si512(out + i, _mm512_permutex2var_epi16(first, low, second));
    _mm512_storeu_si512(out + i + 16, _mm512_permutex2var_epi16(first, high, second));
  }
  for (; i < count; ++i) out[i] = a[i] | (b ? static_cast<std::uint32_t>(b[i]) << 16 : 0u);
}

// One pair's gradient rows: interleaved, and summed per filter for the bias.
RLTSC_AVX512_BF16 void pack_gradient(const std::uint16_t* first, const std::uint16_t* second,
                                     std::uint32_t* out, int64_t pixels, float* bias) {
  interleave(first, second, out, pixels * kFilters);
  // Each pair times (1, 1): the two images' values summed in fp32.
  const __m512bh ones = (__m512bh)_mm512_set1_epi32(0x3F803F80);
  __m512 sum_low = _mm512_loadu_ps(bias), sum_high = _mm512_loadu_ps(bias + 16);
  for (int64_t p = 0; p < pixels; ++p) {
    sum_low = _mm512_dpbf16_ps(sum_low, (__m512bh)_mm512_loadu_si512(out + p * kFilters), ones);
    sum_high = _mm512_dpbf16_ps(sum_high, (__m512bh)_mm512_loadu_si512(out + p * kFilters + 16), ones);
  }
  _mm512_storeu_ps(bias, sum_low);
  _mm512_storeu_ps(bias + 16, sum_high);
}

// sums[j][o] += sum over the rows' pixels of x(pixel's tap)[j] * dy(pixel)[o],
// both images of the pair at once, for T input channels and the 32 filters.
template <int T>
RLTSC_AVX512_BF16 void accumulate_tile(const std::uint32_t* x, int64_t x_row_step, int64_t x_step,
                                       const std::uint32_t* dy, int64_t rows, int64_t width, float* sums) {
  __m512 acc[T][2];
  for (int j = 0; j < T; ++j) {
    acc[j][0] = _mm512_loadu_ps(sums + kFilters * j);
    acc[j][1] = _mm512_loadu_ps(sums + kFilters * j + 16);
  }
  for (int64_t r = 0; r < rows; ++r) {
    const std::uint32_t* x_row = x + r * x_row_step;
    const std::uint32_t* dy_row = dy + r * width * kFilters;
    for (int64_t i = 0; i < width; ++i) {
      const __m512bh g0 = (__m512bh)_mm512_loadu_si512(dy_row + i * kFilters);
      const __m512bh g1 = (__m512bh)_mm512_loadu_si512(dy_row + i * kFilters + 16);
      const std::uint32_t* x_pixel = x_row + i * x_step;
      for (int j = 0; j < T; ++j) {
        const __m512bh value = (__m512bh)_mm512_set1_epi32(static_cast<int>(x_pixel[j]));
        acc[j][0] = _mm512_dpbf16_ps(acc[j][0], value, g0);
        acc[j][1] = _mm512_dpbf16_ps(acc[j][1], value, g1);
      }
    }
  }
  for (int j = 0; j < T; ++j) {
    _mm512_storeu_ps(sums + kFilters * j, acc[j][0]);
    _mm512_storeu_ps(sums + kFilters * j + 16, acc[j][1]);
  }
}

using TileKernel = void (*)(const std::uint32_t*, int64_t, int64_t, const std::uint32_t*, int64_t, int64_t,
                            float*);

TileKernel tile_kernel(int64_t width) {
  static const TileKernel kernels[] = {nullptr,
                                       accumulate_tile<1>,
                                       accumulate_tile<2>,
                                       accumulate_tile<3>,
                                       accumulate_tile<4>,
                                       accumulate_tile<5>,
                                       accumulate_tile<6>,
                                       accumulate_tile<7>,
                                       accumulate_tile<8>,
                                       accumulate_tile<9>,
                                       accumulate_tile<10>,
                                       accumulate_tile<11>,
                                       accumulate_tile<12>};
  return kernels[width];
}

#else

bool cpu_runs_kernel() { return false; }

#endif

}  // namespace

bool conv_weight_grad_runs_here() { return cpu_runs_kernel(); }

bool conv_weight_grad_applies(const torch::Tensor& input, const torch::Tensor& grad_output, int64_t kernel,
                              int64_t stride, int64_t padding) {
  if (!cpu_runs_kernel() || !is_nhwc_bf16(input) || !is_nhwc_bf16(grad_output)) return false;
  if (kernel < 1 || stride < 1 || padding < 0) return false;
  const int64_t channels = input.size(1);
  if (channels < 1 || (channels % 8 != 0 && channels > 12)) return false;
  const int64_t height = input.size(2), width = input.size(3);
  if (height + 2 * padding < kernel || width + 2 * padding < kernel) return false;
  return grad_output.size(0) == input.size(0) && grad_output.size(1) == kFilters &&
         grad_output.size(2) == out_size(height, kernel, stride, padding) &&
         grad_output.size(3) == out_size(width, kernel, stride, padding);
}

std::pair<torch::Tensor, torch::Tensor> conv_weight_grad(const torch::Tensor& input,
                                                         const torch::Tensor& grad_output, int64_t kernel,
                                                         int64_t stride, int64_t padding) {
  TORCH_CHECK(conv_weight_grad_applies(input, grad_output, kernel, stride, padding),
              "conv_weight_grad: needs an AVX512-BF16 CPU, bf16 channels-last maps, 32 filters and the "
              "convolution's shapes; got input ",
              input.sizes(), ", output gradient ", grad_output.sizes(), ", kernel ", kernel, ", stride ",
              stride, ", padding ", padding);
#ifdef RLTSC_WEIGHT_GRAD_KERNEL
  const int64_t batch = input.size(0), channels = input.size(1), height = input.size(2),
                width = input.size(3);
  const int64_t out_height = grad_output.size(2), out_width = grad_output.size(3);
  const int64_t pairs = (batch + 1) / 2, padded_height = height + 2 * padding,
                padded_width = width + 2 * padding;
  const int64_t taps = kernel * kernel, columns = taps * channels;
  const int64_t x_pair_size = padded_height * padded_width * channels,
                dy_pair_size = out_height * out_width * kFilters;
  // Both maps as pairs, the input zero-bordered so that no tap needs a bounds
  // check; in buffers kept between calls (~30 MB at batch 128), since fresh
  // ones of that size come from mmap, page by page.
  thread_local std::vector<std::uint32_t> x_buffer, dy_buffer;
  x_buffer.resize(std::max<size_t>(x_buffer.size(), pairs * x_pair_size));
  dy_buffer.resize(std::max<size_t>(dy_buffer.size(), pairs * dy_pair_size));
  const auto* x = reinterpret_cast<const std::uint16_t*>(input.data_ptr());
  const auto* dy = reinterpret_cast<const std::uint16_t*>(grad_output.data_ptr());
  std::uint32_t* xp = x_buffer.data();
  std::uint32_t* dyp = dy_buffer.data();
  const int threads = std::max(1, at::get_num_threads());
  std::vector<float> bias_sums(static_cast<size_t>(threads) * kFilters, 0.0f);
  std::vector<float> weight_sums(static_cast<size_t>(threads) * columns * kFilters, 0.0f);
  const int64_t x_image = height * width * channels, dy_image = out_height * out_width * kFilters;

  at::parallel_for(0, pairs, 1, [&](int64_t begin, int64_t end) {
    float* bias = bias_sums.data() + slot(threads) * kFilters;
    for (int64_t m = begin; m < end; ++m) {
      const bool has_second = 2 * m + 1 < batch;
      std::uint32_t* out = xp + m * x_pair_size;
      const int64_t border_rows = padding * padded_width * channels, border = padding * channels;
      std::memset(out, 0, border_rows * sizeof *out);
      std::memset(out + (padded_height - padding) * padded_width * channels, 0, border_rows * sizeof *out);
      for (int64_t y = 0; y < height; ++y) {
        std::uint32_t* row = out + (y + padding) * padded_width * channels;
        std::memset(row, 0, border * sizeof *row);
        std::memset(row + (padding + width) * channels, 0, border * sizeof *row);
        const std::uint16_t* first = x + 2 * m * x_image + y * width * channels;
        interleave(first, has_second ? first + x_image : nullptr, row + border, width * channels);
      }
      const std::uint16_t* first = dy + 2 * m * dy_image;
      pack_gradient(first, has_second ? first + dy_image : nullptr, dyp + m * dy_pair_size,
                    out_height * out_width, bias);
    }
  });

  const int64_t tile = tile_width(channels);
  const TileKernel accumulate = tile_kernel(tile);
  at::parallel_for(0, pairs, 1, [&](int64_t begin, int64_t end) {
    float* sums = weight_sums.data() + slot(threads) * columns * kFilters;
    for (int64_t m = begin; m < end; ++m) {
      const std::uint32_t* x_pair = xp + m * x_pair_size;
      const std::uint32_t* dy_pair = dyp + m * dy_pair_size;
      for (int64_t y0 = 0; y0 < out_height; y0 += kRowBlock) {
        const int64_t rows = std::min(kRowBlock, out_height - y0);
        for (int64_t tap = 0; tap < taps; ++tap) {
          const int64_t kh = tap / kernel, kw = tap % kernel;
          const std::uint32_t* x_tap = x_pair + ((y0 * stride + kh) * padded_width + kw) * channels;
          for (int64_t c0 = 0; c0 < channels; c0 += tile) {
            accumulate(x_tap + c0, stride * padded_width * channels, stride * channels,
                       dy_pair + y0 * out_width * kFilters, rows, out_width,
                       sums + (tap * channels + c0) * kFilters);
          }
        }
      }
    }
  });

  // [32, C, k, k] channels-last holds (o, kh, kw, c) in that order.
  torch::Tensor weight_grad =
      torch::empty({kFilters, channels, kernel, kernel}, torch::TensorOptions().dtype(torch::kFloat))
          .contiguous(torch::MemoryFormat::ChannelsLast);
  torch::Tensor bias_grad = torch::zeros({kFilters}, torch::kFloat);
  float* w = weight_grad.data_ptr<float>();
  float* b = bias_grad.data_ptr<float>();
  for (int64_t o = 0; o < kFilters; ++o) {
    for (int64_t column = 0; column < columns; ++column) {
      float sum = 0.0f;
      for (int t = 0; t < threads; ++t) sum += weight_sums[(t * columns + column) * kFilters + o];
      w[o * columns + column] = sum;
    }
    for (int t = 0; t < threads; ++t) b[o] += bias_sums[t * kFilters + o];
  }
  return {weight_grad, bias_grad};
#else
  TORCH_CHECK(false, "conv_weight_grad: built without the x86 kernel");
#endif
}

}  // namespace rltsc_agent
