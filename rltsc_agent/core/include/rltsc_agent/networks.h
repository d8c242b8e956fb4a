#pragma once

#include <torch/torch.h>

#include <utility>

#include "rltsc_agent/augmentation.h"

namespace rltsc_agent {

/// An encoder's two outputs: the conv activations (bf16 under bf16
/// autocast, NHWC in memory under channels_last) and the normalised feature
/// computed from them.
struct EncoderOutput {
  torch::Tensor conv;     ///< [B, 32, H', W'] (flat_dim values per sample)
  torch::Tensor feature;  ///< [B, feature_dim], fp32
};

/// A weight [out, C * H * W] with its columns reordered from (c, h, w) to
/// (h, w, c) and cast to `dtype`, differentiable (its gradient comes back in
/// the weight's own order).
torch::Tensor nhwc_columns(const torch::Tensor& weight, int64_t channels, torch::ScalarType dtype);

/// nhwc_columns of one weight, kept between passes: a pass without a graph
/// reuses the last one while the weight is unchanged (the same storage, held
/// here so that no other can take its place, and the same version counter,
/// which every in-place write through the parameter bumps: an optimiser
/// step, an EMA update, a checkpoint load). A pass that records a graph
/// always makes its own. In an update the target encodings reuse what the
/// online pass made, and acting reuses it until the next step. One thread
/// at a time, like the module that holds it.
class NhwcColumnsCache {
 public:
  torch::Tensor get(const torch::Tensor& weight, int64_t channels, torch::ScalarType dtype);

 private:
  torch::Tensor columns_;
  c10::Storage weight_storage_;
  int64_t weight_offset_ = -1, weight_version_ = -1, channels_ = 0;
};

/// `fc` on conv activations [B, C, H, W], flattened in their memory order:
/// an NHWC map is read as it lies, (h, w, c), with the weight's columns
/// (kept in NCHW order, so checkpoints are unchanged) permuted to match.
/// Flattening NHWC to NCHW would copy the activations, and its gradient
/// arrives NCHW at an NHWC ReLU, whose mixed-layout backward is ~25x slower.
/// `weight_dtype`: the dtype the weight is cast to (bf16 under autocast);
/// `cache`: where the permuted weight is kept between passes (optional).
torch::Tensor linear_on_map(torch::nn::Linear& fc, const torch::Tensor& map, torch::ScalarType weight_dtype,
                            NhwcColumnsCache* cache = nullptr);

/// Linear (linear_on_map) then LayerNorm on conv activations: the top of
/// every encoder and, under actor_head=own, the actor's own head (CURL's
/// actor encoder fc + ln). The Linear runs under bf16 autocast when `bf16`
/// (CPU), LayerNorm in fp32.
torch::Tensor project_and_normalize(torch::nn::Linear& fc, torch::nn::LayerNorm& norm,
                                    const torch::Tensor& conv, bool bf16, NhwcColumnsCache* cache = nullptr);

/// The actor's own head on the student's detached conv output.
struct FeatureHeadImpl : torch::nn::Module {
  FeatureHeadImpl(int64_t flat_dim, int64_t feature_dim, bool bf16);
  torch::Tensor forward(const torch::Tensor& conv);
  torch::nn::Linear fc{nullptr};
  torch::nn::LayerNorm norm{nullptr};
  bool bf16;
  NhwcColumnsCache fc_columns;
};
TORCH_MODULE(FeatureHead);

/// Pixel encoder: uint8-range input [B, C, H, W] -> feature [B, feature_dim].
/// `residual`: conv3x3/2 (C -> 32), `blocks` x (conv3x3-ReLU-conv3x3 + x),
/// ReLU, Linear, LayerNorm. `curl`: 4 x conv3x3 (32, strides
/// 2,1,1,1, no padding, ReLU), Linear, LayerNorm (the Linear on all the
/// conv values: linear_on_map). The flattened size
/// comes from a dummy forward, never from the image size by hand.
struct EncoderImpl : torch::nn::Module {
  EncoderImpl(bool curl_layout, int64_t channels, int64_t height, int64_t width, int64_t feature_dim,
              int blocks);
  /// The feature only.
  torch::Tensor forward(const torch::Tensor& pixels);
  /// The conv activations and the feature, in one pass.
  EncoderOutput encode(const torch::Tensor& pixels);

  /// What the convolutions read: pixels / 255, bf16 under bf16 on a CPU,
  /// NHWC under channels_last. Augmented views are written in it directly
  /// (shift_images_as), and encode_input / forward_input take them as they are.
  InputFormat input_format() const;
  torch::Tensor input(const torch::Tensor& pixels) const;
  EncoderOutput encode_input(const torch::Tensor& input);
  torch::Tensor forward_input(const torch::Tensor& input);
  /// The convolutions on an input, [B, 32, H', W'] in the input's layout.
  torch::Tensor conv_features(const torch::Tensor& input);

  bool curl_layout;
  torch::nn::Conv2d stem{nullptr};
  torch::nn::ModuleList convs;
  torch::nn::Linear fc{nullptr};
  torch::nn::LayerNorm norm{nullptr};
  int64_t flat_dim = 0;
  int64_t chunk = 0;           ///< >0: encode the batch in chunks of this size
  bool bf16 = false;           ///< CPU bf16 autocast for the convolutions
  bool channels_last = false;  ///< NHWC activations and weights (see use_channels_last)
  /// ReLU and the residual sums inside oneDNN's convolutions where they can
  /// be (fused_conv.h; the config's fused_conv)
  bool fused_convolutions = false;
  /// Their weight gradients in the core's own loop where it applies
  /// (conv_weight_grad.h; the config's conv_weight_grad)
  bool own_weight_gradients = false;
  NhwcColumnsCache fc_columns;

  /// Stores the conv weights as NHWC and runs activations NHWC: oneDNN's
  /// fast bf16 convolutions need that layout. Values are unchanged.
  void use_channels_last();
};
TORCH_MODULE(Encoder);

/// Linear-ReLU-Linear-ReLU-Linear.
torch::nn::Sequential make_mlp(int64_t in, int64_t hidden, int64_t out);

/// `mlp` on `input`; with `bf16` (CPU) every layer but the last runs under
/// bf16 autocast and the last in fp32 on the fp32 cast of its input, so the
/// output (a Q value, the policy's mean and log-std) keeps fp32 precision.
torch::Tensor mlp_forward(torch::nn::Sequential& mlp, const torch::Tensor& input, bool bf16);

/// Twin Q heads on [feature, action].
struct CriticImpl : torch::nn::Module {
  CriticImpl(int64_t feature_dim, int64_t action_dim, int64_t hidden);
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& feature, const torch::Tensor& action);
  torch::nn::Sequential q1{nullptr}, q2{nullptr};
  bool bf16 = false;  ///< hidden layers under bf16 autocast (mlp_forward)
};
TORCH_MODULE(Critic);

/// What the actor returns for a batch of features.
struct PolicyOutput {
  torch::Tensor mean_action;  ///< tanh(mu): the deterministic action
  torch::Tensor action;       ///< tanh(mu + std * eps)
  torch::Tensor log_prob;     ///< [B, 1], log density of `action`
};

/// tanh-squashed Gaussian policy; log-std squashed into [log_std_min, log_std_max].
struct ActorImpl : torch::nn::Module {
  ActorImpl(int64_t feature_dim, int64_t action_dim, int64_t hidden, double log_std_min, double log_std_max);
  /// `noise` [B, A] standard normal draws (given, so callers control RNG).
  PolicyOutput forward(const torch::Tensor& feature, const torch::Tensor& noise);
  torch::nn::Sequential trunk{nullptr};
  double log_std_min, log_std_max;
  bool bf16 = false;  ///< hidden layers under bf16 autocast (mlp_forward)
  /// log_prob by CURL's formula (curl_squashed_gaussian_log_prob), else the exact one.
  bool curl_log_prob = false;
};
TORCH_MODULE(Actor);

/// log N(u; mu, exp(log_std)) - sum log(1 - tanh(u)^2), per row: the density
/// of a = tanh(u). The Jacobian term uses 2 (log 2 - u - softplus(-2u)),
/// exact and finite where 1 - tanh^2 underflows.
torch::Tensor squashed_gaussian_log_prob(const torch::Tensor& u, const torch::Tensor& mu,
                                         const torch::Tensor& log_std);

/// CURL's form of the same density: the Gaussian term on the noise itself,
/// sum(-eps^2 / 2 - log_std) - (A / 2) log(2 pi), and the Jacobian term
/// sum log(relu(1 - tanh(u)^2) + 1e-6), which saturates at log(1e-6) where
/// tanh(u) rounds to +-1.
torch::Tensor curl_squashed_gaussian_log_prob(const torch::Tensor& noise, const torch::Tensor& log_std,
                                              const torch::Tensor& squashed_action);

/// Orthogonal Linear weights, delta-orthogonal conv weights (ReLU gain),
/// zero biases.
void initialize_weights(torch::nn::Module& module);

/// target <- rate * source + (1 - rate) * target, parameter by parameter.
void soft_update(torch::nn::Module& target, const torch::nn::Module& source, double rate);

}  // namespace rltsc_agent
