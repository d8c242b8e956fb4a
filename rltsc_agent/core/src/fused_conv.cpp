#include "rltsc_agent/fused_conv.h"

#include <torch/version.h>

#ifdef RLTSC_HAVE_DNNL
#include <oneapi/dnnl/dnnl.hpp>
#endif

#include <map>
#include <tuple>
#include <unordered_map>

#include "rltsc_agent/conv_weight_grad.h"

namespace rltsc_agent {

#ifdef RLTSC_HAVE_DNNL

namespace {

bool is_nhwc(const torch::Tensor& tensor) {
  return tensor.dim() == 4 && tensor.is_contiguous(torch::MemoryFormat::ChannelsLast);
}

// The convolution's padding where it is explicit and the same both ways,
// else -1 ("same", "valid" or uneven). libtorch 2 holds it in a std::variant,
// 1.13 in c10's own.
int64_t even_padding(const torch::nn::detail::ConvNdOptions<2>& options) {
#if TORCH_VERSION_MAJOR >= 2
  const auto* padding = std::get_if<torch::ExpandingArray<2>>(&options.padding());
#else
  const auto* padding = c10::get_if<torch::ExpandingArray<2>>(&options.padding());
#endif
  if (padding == nullptr || (**padding)[0] != (**padding)[1]) return -1;
  return (**padding)[0];
}

using dnnl::memory;

dnnl::engine& cpu_engine() {
  static dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

// A convolution's shape and post-ops: what its primitive is made for.
struct ConvShape {
  int64_t batch, channels, height, width, filters, kernel, stride, padding;
  bool residual, relu;
  auto tied() const {
    return std::tie(batch, channels, height, width, filters, kernel, stride, padding, residual, relu);
  }
  bool operator<(const ConvShape& other) const { return tied() < other.tied(); }
  int64_t out_size(int64_t size) const { return (size + 2 * padding - kernel) / stride + 1; }
};

// oneDNN's primitive for one shape, and the reorder of torch's OHWI weight
// into the layout that primitive reads. Made once a shape (a few ms of JIT
// the first time): the learner runs the same few shapes every update.
struct ConvPrimitive {
  dnnl::convolution_forward::primitive_desc descriptor;
  dnnl::convolution_forward convolution;
  memory::desc weight_in_torch_layout;
  bool reorders_weight;
  dnnl::reorder weight_reorder;
};

ConvPrimitive make_primitive(const ConvShape& s) {
  const auto bf16 = memory::data_type::bf16;
  const memory::desc src({s.batch, s.channels, s.height, s.width}, bf16, memory::format_tag::nhwc);
  const memory::desc dst({s.batch, s.filters, s.out_size(s.height), s.out_size(s.width)}, bf16,
                         memory::format_tag::nhwc);
  const memory::desc any_weight({s.filters, s.channels, s.kernel, s.kernel}, bf16, memory::format_tag::any);
  const memory::desc bias({s.filters}, bf16, memory::format_tag::a);
  dnnl::post_ops ops;
  if (s.residual) ops.append_binary(dnnl::algorithm::binary_add, dst);
  if (s.relu) ops.append_eltwise(1.0f, dnnl::algorithm::eltwise_relu, 0.0f, 0.0f);
  dnnl::primitive_attr attr;
  attr.set_post_ops(ops);
  const dnnl::convolution_forward::desc desc(
      dnnl::prop_kind::forward_training, dnnl::algorithm::convolution_direct, src, any_weight, bias, dst,
      {s.stride, s.stride}, {s.padding, s.padding}, {s.padding, s.padding});
  ConvPrimitive p{dnnl::convolution_forward::primitive_desc(desc, attr, cpu_engine()), {}, {}, false, {}};
  p.convolution = dnnl::convolution_forward(p.descriptor);
  p.weight_in_torch_layout =
      memory::desc({s.filters, s.channels, s.kernel, s.kernel}, bf16, memory::format_tag::ohwi);
  p.reorders_weight = p.descriptor.weights_desc() != p.weight_in_torch_layout;
  if (p.reorders_weight) {
    p.weight_reorder = dnnl::reorder(dnnl::reorder::primitive_desc(
        cpu_engine(), p.weight_in_torch_layout, cpu_engine(), p.descriptor.weights_desc()));
  }
  return p;
}

ConvPrimitive& primitive_for(const ConvShape& shape) {
  thread_local std::map<ConvShape, ConvPrimitive> primitives;
  auto found = primitives.find(shape);
  if (found == primitives.end()) found = primitives.emplace(shape, make_primitive(shape)).first;
  return found->second;
}

void* data(const torch::Tensor& tensor) { return const_cast<void*>(tensor.data_ptr()); }

// The forward in oneDNN; `weight` and `bias` already bf16 (OHWI, [O]).
torch::Tensor run_convolution(const torch::Tensor& input, const torch::Tensor& weight,
                              const torch::Tensor& bias, const torch::Tensor& residual, int64_t stride,
                              int64_t padding, bool relu) {
  const ConvShape shape{input.size(0),  input.size(1), input.size(2), input.size(3),      weight.size(0),
                        weight.size(2), stride,        padding,       residual.defined(), relu};
  ConvPrimitive& p = primitive_for(shape);
  torch::Tensor output =
      torch::empty({shape.batch, shape.filters, shape.out_size(shape.height), shape.out_size(shape.width)},
                   input.options().memory_format(torch::MemoryFormat::ChannelsLast));
  TORCH_CHECK(!residual.defined() || residual.sizes() == output.sizes(), "fused_conv: a residual of ",
              residual.sizes(), " for an output of ", output.sizes());
  thread_local dnnl::stream stream(cpu_engine());
  memory weights(p.weight_in_torch_layout, cpu_engine(), data(weight));
  if (p.reorders_weight) {
    memory reordered(p.descriptor.weights_desc(), cpu_engine());
    p.weight_reorder.execute(stream, weights, reordered);
    weights = reordered;
  }
  std::unordered_map<int, memory> args{
      {DNNL_ARG_SRC, memory(p.descriptor.src_desc(), cpu_engine(), data(input))},
      {DNNL_ARG_WEIGHTS, weights},
      {DNNL_ARG_BIAS, memory(p.descriptor.bias_desc(), cpu_engine(), data(bias))},
      {DNNL_ARG_DST, memory(p.descriptor.dst_desc(), cpu_engine(), data(output))}};
  if (residual.defined()) {
    args.emplace(DNNL_ARG_ATTR_MULTIPLE_POST_OP(0) | DNNL_ARG_SRC_1,
                 memory(p.descriptor.dst_desc(), cpu_engine(), data(residual)));
  }
  p.convolution.execute(stream, args);
  stream.wait();
  return output;
}

struct FusedConvolution : torch::autograd::Function<FusedConvolution> {
  static torch::Tensor forward(torch::autograd::AutogradContext* context, const torch::Tensor& input,
                               const torch::Tensor& weight, const torch::Tensor& bias,
                               const torch::Tensor& residual, int64_t stride, int64_t padding, bool relu,
                               bool own_weight_grad) {
    // As autocast casts them for a bf16 convolution.
    const torch::Tensor low_weight = weight.to(torch::kBFloat16);
    const torch::Tensor low_bias = bias.to(torch::kBFloat16);
    const bool has_residual = residual.numel() > 0;
    torch::Tensor output = run_convolution(input, low_weight, low_bias,
                                           has_residual ? residual : torch::Tensor(), stride, padding, relu);
    context->save_for_backward({input, low_weight, relu ? output : torch::Tensor()});
    context->saved_data["stride"] = stride;
    context->saved_data["padding"] = padding;
    context->saved_data["relu"] = relu;
    context->saved_data["residual"] = has_residual;
    context->saved_data["input_grad"] = input.requires_grad();
    context->saved_data["own_weight_grad"] = own_weight_grad;
    return output;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* context,
                                                 torch::autograd::variable_list grads) {
    const auto saved = context->get_saved_variables();
    const torch::Tensor &input = saved[0], &low_weight = saved[1], &output = saved[2];
    const int64_t stride = context->saved_data["stride"].toInt();
    const int64_t padding = context->saved_data["padding"].toInt();
    torch::Tensor grad = grads[0];
    if (context->saved_data["relu"].toBool()) grad = at::threshold_backward(grad, output, 0);
    const bool input_grad = context->saved_data["input_grad"].toBool();
    const int64_t kernel = low_weight.size(2);
    // The weight's and bias's gradients in the core's own loop where asked
    // and it runs (conv_weight_grad.h: oneDNN 2.6's is the slowest kernel of
    // an update), fp32 as the parameters are; the input's in oneDNN.
    const bool asked = context->saved_data["own_weight_grad"].toBool();
    if (asked) grad = grad.contiguous(torch::MemoryFormat::ChannelsLast);  // the loop reads NHWC
    const bool own_weight_grad = asked && conv_weight_grad_applies(input, grad, kernel, stride, padding);
    auto [grad_input, grad_weight, grad_bias] = at::convolution_backward(
        grad, input, low_weight, at::OptionalIntArrayRef(low_weight.size(0)), {stride, stride},
        {padding, padding}, {1, 1}, false, {0, 0}, 1, {input_grad, !own_weight_grad, !own_weight_grad});
    if (own_weight_grad) {
      std::tie(grad_weight, grad_bias) = conv_weight_grad(input, grad, kernel, stride, padding);
    }
    // Back to the fp32 parameters, as autocast's casts pass their gradients.
    return {grad_input,
            grad_weight.to(torch::kFloat),
            grad_bias.to(torch::kFloat),
            context->saved_data["residual"].toBool() ? grad : torch::Tensor(),
            torch::Tensor(),
            torch::Tensor(),
            torch::Tensor(),
            torch::Tensor()};
  }
};

}  // namespace

bool fused_conv_built() { return true; }

bool fused_conv_applies(const torch::Tensor& input, const torch::nn::Conv2dImpl& conv) {
  const auto& options = conv.options;
  const auto& weight = conv.weight;
  return input.is_cpu() && input.scalar_type() == torch::kBFloat16 && is_nhwc(input) && weight.is_cpu() &&
         weight.scalar_type() == torch::kFloat && is_nhwc(weight) && conv.bias.defined() &&
         weight.size(2) == weight.size(3) && options.groups() == 1 && options.dilation()->at(0) == 1 &&
         options.dilation()->at(1) == 1 && options.stride()->at(0) == options.stride()->at(1) &&
         even_padding(options) >= 0;
}

torch::Tensor fused_conv(const torch::Tensor& input, torch::nn::Conv2dImpl& conv,
                         const torch::Tensor& residual, bool relu, bool own_weight_grad) {
  TORCH_CHECK(fused_conv_applies(input, conv),
              "fused_conv: needs a CPU bf16 NHWC input and an NHWC fp32 weight");
  const int64_t stride = conv.options.stride()->at(0);
  const int64_t padding = even_padding(conv.options);
  if (residual.defined()) {
    TORCH_CHECK(residual.scalar_type() == torch::kBFloat16 && is_nhwc(residual),
                "fused_conv: the residual must be bf16 NHWC like the output");
  }
  // libtorch 1.13's Function::apply takes no undefined tensor: an empty one
  // stands for "no residual".
  const torch::Tensor sum = residual.defined() ? residual : torch::empty({0}, input.options());
  return FusedConvolution::apply(input, conv.weight, conv.bias, sum, stride, padding, relu, own_weight_grad);
}

#else  // built without oneDNN's headers: the encoder keeps torch's ops

bool fused_conv_built() { return false; }

bool fused_conv_applies(const torch::Tensor&, const torch::nn::Conv2dImpl&) { return false; }

torch::Tensor fused_conv(const torch::Tensor&, torch::nn::Conv2dImpl&, const torch::Tensor&, bool, bool) {
  TORCH_CHECK(false, "fused_conv: this build has no oneDNN headers (libdnnl-dev)");
}

#endif

}  // namespace rltsc_agent
