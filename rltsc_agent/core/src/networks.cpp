#include "rltsc_agent/networks.h"

#include <ATen/Parallel.h>
#include <ATen/autocast_mode.h>
#include <torch/version.h>

#include <cmath>

#include "bf16_bits.h"
#include "rltsc_agent/fused_conv.h"

namespace rltsc_agent {
namespace {

namespace nn = torch::nn;

nn::Conv2d conv3x3(int64_t in, int64_t out, int64_t stride, int64_t padding) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, 3).stride(stride).padding(padding));
}

// Casts to bf16 only inside this scope; LayerNorm in 1.13 refuses bf16 input
// with fp32 weights, so callers cast back before normalising.
// (libtorch 2.4 replaced the CPU-only calls with per-device ones: a GPU
// machine's PyTorch builds this too.)
struct AutocastScope {
  explicit AutocastScope(bool on) : on(on) {
    if (!on) return;
#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 4)
    at::autocast::set_autocast_enabled(at::kCPU, true);
    at::autocast::set_autocast_dtype(at::kCPU, at::kBFloat16);
#else
    at::autocast::set_cpu_enabled(true);
    at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
#endif
  }
  ~AutocastScope() {
    if (!on) return;
#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 4)
    at::autocast::set_autocast_enabled(at::kCPU, false);
#else
    at::autocast::set_cpu_enabled(false);
#endif
    at::autocast::clear_cache();
  }
  bool on;
};

}  // namespace

EncoderImpl::EncoderImpl(bool curl, int64_t channels, int64_t height, int64_t width, int64_t feature_dim,
                         int blocks)
    : curl_layout(curl) {
  constexpr int64_t kFilters = 32;
  if (curl) {
    stem = register_module("stem", conv3x3(channels, kFilters, 2, 0));
    for (int i = 0; i < 3; ++i) convs->push_back(conv3x3(kFilters, kFilters, 1, 0));
  } else {
    stem = register_module("stem", conv3x3(channels, kFilters, 2, 1));
    for (int i = 0; i < 2 * blocks; ++i) convs->push_back(conv3x3(kFilters, kFilters, 1, 1));
  }
  register_module("convs", convs);
  {
    torch::NoGradGuard no_grad;
    flat_dim = conv_features(input(torch::zeros({1, channels, height, width}))).numel();
  }
  fc = register_module("fc", nn::Linear(flat_dim, feature_dim));
  norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({feature_dim})));
}

void EncoderImpl::use_channels_last() {
  channels_last = true;
  torch::NoGradGuard no_grad;
  auto to_nhwc = [](nn::Conv2d& conv) {
    conv->weight.set_data(conv->weight.contiguous(torch::MemoryFormat::ChannelsLast));
  };
  to_nhwc(stem);
  for (auto& module : *convs) {
    nn::Conv2d conv(std::dynamic_pointer_cast<nn::Conv2dImpl>(module));
    to_nhwc(conv);
  }
}

InputFormat EncoderImpl::input_format() const {
  // bf16: the cast autocast would make at the first convolution, made
  // before the NHWC copy so that the copy moves half the bytes.
  const bool low = bf16 && stem->weight.device().is_cpu();
  return {1.0 / 255.0, low ? torch::kBFloat16 : torch::kFloat, channels_last};
}

torch::Tensor EncoderImpl::input(const torch::Tensor& pixels) const {
  return to_input_format(pixels.to(torch::kFloat), input_format());
}

torch::Tensor EncoderImpl::conv_features(const torch::Tensor& input) {
  const bool fused = fused_convolutions && fused_conv_applies(input, *stem);
  // relu?(conv(x) + residual?): in one oneDNN convolution where fused (the
  // residual encoder's stem too, for the weight gradient's own loop), else
  // the sum and ReLU write into the convolution's fresh output (a
  // convolution's backward needs its input, not its output): no extra
  // 128x32x42x42 buffers, with or without a graph.
  auto layer = [fused, this](nn::Conv2dImpl& conv, const torch::Tensor& x, const torch::Tensor& residual,
                             bool relu) {
    if (fused) return fused_conv(x, conv, residual, relu, own_weight_gradients);
    torch::Tensor y = conv.forward(x);
    if (residual.defined()) y.add_(residual);
    return relu ? y.relu_() : y;
  };
  auto conv = [this](size_t i) -> nn::Conv2dImpl& { return *convs[i]->as<nn::Conv2d>(); };
  const torch::Tensor none;
  if (curl_layout) {
    torch::Tensor x = layer(*stem, input, none, true);
    for (size_t i = 0; i < convs->size(); ++i) x = layer(conv(i), x, none, true);
    return x;
  }
  // The final ReLU goes with the last block's sum (with the stem when there
  // are no blocks).
  const size_t blocks = convs->size() / 2;
  torch::Tensor x = layer(*stem, input, none, blocks == 0);
  for (size_t b = 0; b < blocks; ++b) {
    const torch::Tensor inner = layer(conv(2 * b), x, none, true);
    x = layer(conv(2 * b + 1), inner, x, b + 1 == blocks);
  }
  return x;
}

EncoderOutput EncoderImpl::encode(const torch::Tensor& pixels) { return encode_input(input(pixels)); }

EncoderOutput EncoderImpl::encode_input(const torch::Tensor& input) {
  auto encode_part = [this](const torch::Tensor& part) {
    EncoderOutput out;
    {
      AutocastScope autocast(bf16 && part.device().is_cpu());
      out.conv = conv_features(part);
    }
    out.feature = project_and_normalize(fc, norm, out.conv, bf16, &fc_columns);
    return out;
  };
  if (chunk <= 0 || input.size(0) <= chunk) return encode_part(input);
  std::vector<torch::Tensor> convs, features;
  for (const torch::Tensor& part : input.split(chunk)) {
    EncoderOutput out = encode_part(part);
    convs.push_back(out.conv);
    features.push_back(out.feature);
  }
  return {torch::cat(convs), torch::cat(features)};
}

torch::Tensor EncoderImpl::forward(const torch::Tensor& pixels) { return encode(pixels).feature; }

torch::Tensor EncoderImpl::forward_input(const torch::Tensor& input) { return encode_input(input).feature; }

namespace {

// The fc's weight [out, C * P] with its columns reordered between (c, p), the
// NCHW order the parameter keeps, and (p, c), the order of an NHWC map (P =
// H * W), cast on the way: fp32 -> bf16 forward, bf16 -> fp32 for the
// gradient. One plain loop each way, rounding on the bits; torch's permuted
// copy with a cast goes through its generic strided loop and c10's per-value
// conversion (a 50 x 56448 weight: ~1.0 against ~1.8-3 ms forward, ~1.0
// against ~1.8 ms for the gradient).
struct NhwcColumnsBf16 : torch::autograd::Function<NhwcColumnsBf16> {
  static torch::Tensor forward(torch::autograd::AutogradContext* context, const torch::Tensor& weight,
                               int64_t channels) {
    context->saved_data["channels"] = channels;
    const torch::Tensor source = weight.contiguous();
    torch::Tensor out = torch::empty(source.sizes(), source.options().dtype(torch::kBFloat16));
    const int64_t positions = source.size(1) / channels;
    const float* in = source.data_ptr<float>();
    auto* result = reinterpret_cast<std::uint16_t*>(out.data_ptr());
    at::parallel_for(0, source.size(0), 1, [&](int64_t begin, int64_t end) {
      for (int64_t row = begin; row < end; ++row) {
        const float* from = in + row * channels * positions;
        std::uint16_t* to = result + row * channels * positions;
        for (int64_t p = 0; p < positions; ++p) {
          for (int64_t c = 0; c < channels; ++c) to[p * channels + c] = bf16_bits(from[c * positions + p]);
        }
      }
    });
    return out;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* context,
                                                 torch::autograd::variable_list grads) {
    const int64_t channels = context->saved_data["channels"].toInt();
    const torch::Tensor grad = grads[0].to(torch::kBFloat16).contiguous();
    torch::Tensor out = torch::empty(grad.sizes(), grad.options().dtype(torch::kFloat));
    const int64_t positions = grad.size(1) / channels;
    const auto* in = reinterpret_cast<const std::uint16_t*>(grad.data_ptr());
    float* result = out.data_ptr<float>();
    at::parallel_for(0, grad.size(0), 1, [&](int64_t begin, int64_t end) {
      for (int64_t row = begin; row < end; ++row) {
        const std::uint16_t* from = in + row * channels * positions;
        float* to = result + row * channels * positions;
        for (int64_t c = 0; c < channels; ++c) {
          for (int64_t p = 0; p < positions; ++p)
            to[c * positions + p] = float_of_bf16_bits(from[p * channels + c]);
        }
      }
    });
    return {out, torch::Tensor()};
  }
};

}  // namespace

torch::Tensor nhwc_columns(const torch::Tensor& weight, int64_t channels, torch::ScalarType dtype) {
  TORCH_CHECK(weight.dim() == 2 && channels > 0 && weight.size(1) % channels == 0,
              "nhwc_columns: a weight [out, C * H * W] with C = ", channels, " is needed, got ",
              weight.sizes());
  if (weight.is_cpu() && weight.scalar_type() == torch::kFloat && dtype == torch::kBFloat16) {
    return NhwcColumnsBf16::apply(weight, channels);
  }
  const int64_t out = weight.size(0);
  return weight.view({out, channels, -1})
      .permute({0, 2, 1})
      .to(dtype, false, /*copy=*/true, torch::MemoryFormat::Contiguous)
      .view({out, -1});
}

torch::Tensor NhwcColumnsCache::get(const torch::Tensor& weight, int64_t channels, torch::ScalarType dtype) {
  const bool records_graph = torch::GradMode::is_enabled() && weight.requires_grad();
  if (!records_graph && columns_.defined() && columns_.scalar_type() == dtype && channels_ == channels &&
      weight.storage().is_alias_of(weight_storage_) && weight_offset_ == weight.storage_offset() &&
      weight_version_ == weight._version()) {
    return columns_;
  }
  const torch::Tensor columns = nhwc_columns(weight, channels, dtype);
  columns_ = columns.detach();
  weight_storage_ = weight.storage();
  weight_offset_ = weight.storage_offset();
  weight_version_ = weight._version();
  channels_ = channels;
  return columns;
}

torch::Tensor linear_on_map(torch::nn::Linear& fc, const torch::Tensor& map, torch::ScalarType weight_dtype,
                            NhwcColumnsCache* cache) {
  if (map.is_contiguous() || !map.is_contiguous(torch::MemoryFormat::ChannelsLast)) {
    return fc(map.flatten(1));
  }
  const int64_t channels = map.size(1);
  const torch::Tensor weight = cache ? cache->get(fc->weight, channels, weight_dtype)
                                     : nhwc_columns(fc->weight, channels, weight_dtype);
  return torch::linear(map.permute({0, 2, 3, 1}).flatten(1), weight, fc->bias);
}

torch::Tensor project_and_normalize(torch::nn::Linear& fc, torch::nn::LayerNorm& norm,
                                    const torch::Tensor& conv, bool bf16, NhwcColumnsCache* cache) {
  torch::Tensor hidden;
  {
    const bool low = bf16 && conv.device().is_cpu();
    AutocastScope autocast(low);
    hidden = linear_on_map(fc, conv, low ? torch::kBFloat16 : fc->weight.scalar_type(), cache);
  }
  return norm(hidden.to(torch::kFloat));
}

FeatureHeadImpl::FeatureHeadImpl(int64_t flat_dim, int64_t feature_dim, bool bf16) : bf16(bf16) {
  fc = register_module("fc", nn::Linear(flat_dim, feature_dim));
  norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({feature_dim})));
}

torch::Tensor FeatureHeadImpl::forward(const torch::Tensor& conv) {
  return project_and_normalize(fc, norm, conv, bf16, &fc_columns);
}

torch::nn::Sequential make_mlp(int64_t in, int64_t hidden, int64_t out) {
  return nn::Sequential(nn::Linear(in, hidden), nn::ReLU(), nn::Linear(hidden, hidden), nn::ReLU(),
                        nn::Linear(hidden, out));
}

torch::Tensor mlp_forward(torch::nn::Sequential& mlp, const torch::Tensor& input, bool bf16) {
  if (!bf16 || !input.device().is_cpu()) return mlp->forward(input);
  auto layer = mlp->begin();
  const auto output_layer = mlp->end() - 1;
  torch::Tensor x = input;
  {
    AutocastScope autocast(true);
    for (; layer != output_layer; ++layer) x = layer->forward(x);
  }
  return output_layer->forward(x.to(torch::kFloat));
}

CriticImpl::CriticImpl(int64_t feature_dim, int64_t action_dim, int64_t hidden) {
  q1 = register_module("q1", make_mlp(feature_dim + action_dim, hidden, 1));
  q2 = register_module("q2", make_mlp(feature_dim + action_dim, hidden, 1));
}

std::pair<torch::Tensor, torch::Tensor> CriticImpl::forward(const torch::Tensor& feature,
                                                            const torch::Tensor& action) {
  const torch::Tensor input = torch::cat({feature, action}, 1);
  return {mlp_forward(q1, input, bf16), mlp_forward(q2, input, bf16)};
}

ActorImpl::ActorImpl(int64_t feature_dim, int64_t action_dim, int64_t hidden, double min, double max)
    : log_std_min(min), log_std_max(max) {
  trunk = register_module("trunk", make_mlp(feature_dim, hidden, 2 * action_dim));
}

torch::Tensor squashed_gaussian_log_prob(const torch::Tensor& u, const torch::Tensor& mu,
                                         const torch::Tensor& log_std) {
  const torch::Tensor z = (u - mu) * torch::exp(-log_std);
  const torch::Tensor gaussian = -0.5 * z.pow(2) - log_std - 0.5 * std::log(2.0 * M_PI);
  const torch::Tensor log_jacobian = 2.0 * (std::log(2.0) - u - torch::softplus(-2.0 * u));
  return (gaussian - log_jacobian).sum(1, true);
}

torch::Tensor curl_squashed_gaussian_log_prob(const torch::Tensor& noise, const torch::Tensor& log_std,
                                              const torch::Tensor& squashed_action) {
  const torch::Tensor gaussian =
      (-0.5 * noise.pow(2) - log_std).sum(1, true) - 0.5 * std::log(2.0 * M_PI) * noise.size(1);
  return gaussian - torch::log(torch::relu(1.0 - squashed_action.pow(2)) + 1e-6).sum(1, true);
}

PolicyOutput ActorImpl::forward(const torch::Tensor& feature, const torch::Tensor& noise) {
  const auto chunks = mlp_forward(trunk, feature, bf16).chunk(2, 1);
  const torch::Tensor mu = chunks[0];
  const torch::Tensor log_std =
      log_std_min + 0.5 * (log_std_max - log_std_min) * (torch::tanh(chunks[1]) + 1.0);
  const torch::Tensor u = mu + noise * torch::exp(log_std);
  const torch::Tensor action = torch::tanh(u);
  if (curl_log_prob)
    return {torch::tanh(mu), action, curl_squashed_gaussian_log_prob(noise, log_std, action)};
  return {torch::tanh(mu), action, squashed_gaussian_log_prob(u, mu, log_std)};
}

void initialize_weights(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  for (auto& child : module.modules(/*include_self=*/true)) {
    if (auto* linear = child->as<nn::Linear>()) {
      nn::init::orthogonal_(linear->weight);
      nn::init::zeros_(linear->bias);
    } else if (auto* conv = child->as<nn::Conv2d>()) {
      // Delta-orthogonal: only the centre tap, an orthogonal matrix.
      conv->weight.zero_();
      const int64_t centre = conv->weight.size(2) / 2;
      torch::Tensor tap = torch::empty({conv->weight.size(0), conv->weight.size(1)});
      nn::init::orthogonal_(tap, std::sqrt(2.0));
      conv->weight.select(3, centre).select(2, centre).copy_(tap);
      nn::init::zeros_(conv->bias);
    }
  }
}

void soft_update(torch::nn::Module& target, const torch::nn::Module& source, double rate) {
  torch::NoGradGuard no_grad;
  const auto targets = target.parameters();
  const auto sources = source.parameters();
  TORCH_CHECK(targets.size() == sources.size(), "soft_update: modules differ");
  for (size_t i = 0; i < targets.size(); ++i) targets[i].mul_(1.0 - rate).add_(sources[i], rate);
}

}  // namespace rltsc_agent
