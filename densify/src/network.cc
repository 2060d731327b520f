// Sparse-to-Dense network: ResNet encoder, 1x1 bottleneck, 4-layer decoder,
// 3x3 head, bilinear upsampling (Ma & Karaman 2018; names as the authors').
#include "network.h"

#include <opencv2/imgproc.hpp>
#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <vector>

#include "s2d/core/error.h"
#include "fills/fills.h"
#include "onednn_encoder.h"
#include "s2d/densify/model_file.h"

namespace s2d::net {
namespace {

namespace nn = torch::nn;

// Channel dropout for the "chandrop" first layer (training only). No 1/(1-p)
// rescaling: the depth channel is metric and must keep its units.
constexpr double kChannelDropoutP = 0.2;

nn::Conv2d MakeConv(int64_t in, int64_t out, int64_t k, int64_t stride, int64_t pad,
                    int64_t groups = 1) {
  return nn::Conv2d(
      nn::Conv2dOptions(in, out, k).stride(stride).padding(pad).groups(groups).bias(false));
}

// BN scale and shift per channel, eval-mode statistics.
std::pair<torch::Tensor, torch::Tensor> BnAffine(const nn::BatchNorm2d& bn) {
  torch::Tensor scale = bn->weight / torch::sqrt(bn->running_var + bn->options.eps());
  torch::Tensor shift = bn->bias - bn->running_mean * scale;
  return {scale, shift};
}

// A convolution (or transposed convolution) followed by BN with nothing in
// between. Runs as the two modules, or after Fold() as one convolution with
// the BN folded into weight and bias (the registered parameters stay as they
// are, so the state dict and the model file do not change).
class ConvBn {
 public:
  ConvBn() = default;
  ConvBn(nn::Conv2d conv, nn::BatchNorm2d bn) : conv_(conv), bn_(bn) {}
  ConvBn(nn::ConvTranspose2d deconv, nn::BatchNorm2d bn) : deconv_(deconv), bn_(bn) {}

  torch::Tensor Forward(const torch::Tensor& x) {
    if (!weight_.defined()) {
      return bn_->forward(conv_ ? conv_->forward(x) : deconv_->forward(x));
    }
    if (conv_) {
      const auto& o = conv_->options;
      const auto padding = *c10::get<torch::ExpandingArray<2>>(o.padding());
      // oneDNN-layout activations (SparseToDenseNetImpl::Forward) meet the
      // weights reordered once in Fold(), so no call reorders either.
      if (x.is_mkldnn() && packed_.defined()) {
        return at::mkldnn_convolution(x, packed_, bias_, padding, *o.stride(), *o.dilation(),
                                      o.groups());
      }
      return at::conv2d(x, weight_, bias_, *o.stride(), padding, *o.dilation(), o.groups());
    }
    const auto& o = deconv_->options;
    return at::conv_transpose2d(x, weight_, bias_, *o.stride(),
                                *c10::get<torch::ExpandingArray<2>>(o.padding()), *o.output_padding(),
                                o.groups(), *o.dilation());
  }

  // channels_last: the folded weight in that layout, for convs that see
  // channels-last input (the fast decoder) and so skip a per-call reorder.
  // onednn_pack: also in oneDNN's blocked layout, for oneDNN-tensor input.
  void Fold(bool channels_last = false, bool onednn_pack = false) {
    torch::NoGradGuard no_grad;
    auto [scale, shift] = BnAffine(bn_);
    if (conv_) {
      weight_ = (conv_->weight * scale.view({-1, 1, 1, 1})).contiguous();
      if (channels_last) weight_ = weight_.contiguous(at::MemoryFormat::ChannelsLast);
      if (onednn_pack && at::hasMKLDNN()) {
        const auto& o = conv_->options;
        packed_ = at::mkldnn_reorder_conv2d_weight(
            weight_.to_mkldnn(), *c10::get<torch::ExpandingArray<2>>(o.padding()), *o.stride(),
            *o.dilation(), o.groups());
      }
    } else {
      // ConvTranspose weight is [in, out / groups, kh, kw].
      weight_ = deconv_->weight * scale.view({1, -1, 1, 1});
    }
    bias_ = shift.clone();
  }

  // The folded convolution for the oneDNN encoder (after Fold(); convs only).
  EncoderConv Folded() const {
    const auto& o = conv_->options;
    Require(weight_.defined() && o.groups() == 1 && (*o.stride())[0] == (*o.stride())[1] &&
                (*o.dilation())[0] == 1 && (*o.dilation())[1] == 1,
            "oneDNN encoder: unsupported convolution");
    const auto padding = *c10::get<torch::ExpandingArray<2>>(o.padding());
    Require(padding[0] == padding[1], "oneDNN encoder: asymmetric padding");
    return {weight_.contiguous(), bias_.contiguous(), (*o.stride())[0], padding[0]};
  }

 private:
  nn::Conv2d conv_{nullptr};
  nn::ConvTranspose2d deconv_{nullptr};
  nn::BatchNorm2d bn_{nullptr};
  torch::Tensor weight_, bias_;  // folded; undefined until Fold()
  torch::Tensor packed_;         // weight_ in oneDNN's blocked layout (convs only)
};

// Zero-insertion unpooling x2: each value goes to the top-left of its 2x2 cell.
torch::Tensor Unpool(const torch::Tensor& x) {
  const int64_t n = x.size(0), c = x.size(1), h = x.size(2), w = x.size(3);
  torch::Tensor out = torch::zeros({n, c, h, 2, w, 2}, x.options());
  out.select(5, 0).select(3, 0).copy_(x);
  return out.view({n, c, 2 * h, 2 * w});
}

// Unpool + 5x5 convolution(s) (padding 2) on the shared input, computed the
// fast way (Laina et al. 2016): output pixel (2i+a, 2j+b) only sees the kernel
// taps that land on non-zero unpooled values, i.e. rows {0,2,4} (a = 0) or
// {1,3} (a = 1) of the kernel applied to low-resolution rows i-1..i+1 or
// i..i+1; likewise for columns. Four small convolutions, interleaved.
// Several 5x5 convolutions of the same input are concatenated into one.
class FastUnpoolConv5 {
 public:
  FastUnpoolConv5() = default;
  FastUnpoolConv5(std::vector<nn::Conv2d> convs, std::vector<nn::BatchNorm2d> bns)
      : convs_(std::move(convs)), bns_(std::move(bns)) {}

  bool Ready() const { return live_ || !kernels_.empty(); }

  // Training: the four kernels are sliced from the live 5x5 weights on every
  // forward, so gradients reach the registered parameters and BN runs as a
  // module (batch statistics in train mode). Same output, about a quarter of
  // the decoder's multiply-adds of unpool + 5x5.
  void PrepareLive() {
    live_ = true;
    folded_ = false;
    kernels_.clear();
    bias_ = torch::Tensor();
  }

  void Prepare(bool fold_batchnorm) {
    torch::NoGradGuard no_grad;
    live_ = false;
    std::vector<torch::Tensor> weights, biases;
    for (size_t i = 0; i < convs_.size(); ++i) {
      torch::Tensor w = convs_[i]->weight;
      if (fold_batchnorm) {
        auto [scale, shift] = BnAffine(bns_[i]);
        w = w * scale.view({-1, 1, 1, 1});
        biases.push_back(shift);
      }
      weights.push_back(w);
    }
    torch::Tensor w = torch::cat(weights, 0);
    bias_ = fold_batchnorm ? torch::cat(biases, 0) : torch::Tensor();
    folded_ = fold_batchnorm;
    kernels_ = SplitKernel(w);
    packed_kernels_.clear();
    for (auto& k : kernels_) {
      if (at::hasMKLDNN()) {
        packed_kernels_.push_back(
            at::mkldnn_reorder_conv2d_weight(k.to_mkldnn(), {1, 1}, {1, 1}, {1, 1}, 1));
      }
      k = k.contiguous(at::MemoryFormat::ChannelsLast);
    }
  }

  // Returns one tensor per convolution (in construction order), each after
  // its BN (folded or applied).
  std::vector<torch::Tensor> Forward(const torch::Tensor& x) {
    if (!live_) return ForwardPrepared(x);
    std::vector<torch::Tensor> live_kernels;
    if (live_) {
      std::vector<torch::Tensor> weights;
      for (auto& conv : convs_) weights.push_back(conv->weight);
      live_kernels = SplitKernel(torch::cat(weights, 0));
    }
    const std::vector<torch::Tensor>& kernels = live_ ? live_kernels : kernels_;
    std::vector<torch::Tensor> y;
    for (int a = 0; a < 2; ++a) {
      for (int b = 0; b < 2; ++b) {
        // Pad (left, right, top, bottom): a/b = 0 -> 3 taps centred, 1 -> 2 taps forward.
        torch::Tensor xp = torch::constant_pad_nd(x, {b == 0 ? 1 : 0, 1, a == 0 ? 1 : 0, 1});
        y.push_back(at::conv2d(xp, kernels[2 * a + b], bias_));
      }
    }
    const int64_t n = x.size(0), c = y[0].size(1), h = x.size(2), w = x.size(3);
    torch::Tensor top = torch::stack({y[0], y[1]}, 4).view({n, c, h, 2 * w});
    torch::Tensor bottom = torch::stack({y[2], y[3]}, 4).view({n, c, h, 2 * w});
    torch::Tensor out = torch::stack({top, bottom}, 3).view({n, c, 2 * h, 2 * w});
    std::vector<torch::Tensor> parts;
    int64_t start = 0;
    for (size_t i = 0; i < convs_.size(); ++i) {
      const int64_t channels = convs_[i]->options.out_channels();
      torch::Tensor part = out.narrow(1, start, channels);
      start += channels;
      parts.push_back(folded_ ? part : bns_[i]->forward(part));
    }
    return parts;
  }

 private:
  // Inference form of Forward: channels-last throughout, so the four
  // sub-convolutions need no layout reorders and their outputs interleave in
  // runs of whole channel vectors straight into each part (no pads, no
  // stacks). Symmetric padding 1 for all four: a 3-tap direction gives the
  // h outputs wanted, a 2-tap one h + 1 of which 1..h are wanted.
  // Exception: on a small input (the first decoder layer, 8 x 10 at the
  // default size) oneDNN's blocked kernels on NCHW input beat channels-last
  // by ~15% (measured); the outputs are small, so their strided copy is cheap.
  std::vector<torch::Tensor> ForwardPrepared(const torch::Tensor& input) {
    constexpr int64_t kBlockedMaxPixels = 128;
    const bool blocked =
        !packed_kernels_.empty() && input.size(2) * input.size(3) <= kBlockedMaxPixels;
    const torch::Tensor x =
        input.contiguous(blocked ? at::MemoryFormat::Contiguous : at::MemoryFormat::ChannelsLast);
    const int64_t n = x.size(0), h = x.size(2), w = x.size(3);
    std::vector<torch::Tensor> parts, cells;  // cells: [n][h][a][w][b][c] views of parts
    for (auto& conv : convs_) {
      const int64_t c = conv->options.out_channels();
      torch::Tensor nhwc = torch::empty({n, 2 * h, 2 * w, c}, x.options());
      cells.push_back(nhwc.view({n, h, 2, w, 2, c}));
      parts.push_back(nhwc.permute({0, 3, 1, 2}));
    }
    for (int a = 0; a < 2; ++a) {
      for (int b = 0; b < 2; ++b) {
        torch::Tensor y = Conv(x, (blocked ? packed_kernels_ : kernels_)[2 * a + b], bias_, 1)
                              .permute({0, 2, 3, 1})
                              .narrow(1, a, h)
                              .narrow(2, b, w);
        int64_t start = 0;
        for (size_t i = 0; i < convs_.size(); ++i) {
          const int64_t c = convs_[i]->options.out_channels();
          cells[i].select(4, b).select(2, a).copy_(y.narrow(3, start, c));
          start += c;
        }
      }
    }
    if (!folded_) {
      for (size_t i = 0; i < convs_.size(); ++i) parts[i] = bns_[i]->forward(parts[i]);
    }
    return parts;
  }

  // Stride-1 convolution straight to oneDNN where LibTorch has it: at::conv2d
  // sends small inputs (e.g. 256 x 8 x 10) to its slow reference convolution.
  static torch::Tensor Conv(const torch::Tensor& x, const torch::Tensor& w,
                            const torch::Tensor& bias, int64_t pad) {
    if (at::hasMKLDNN() && x.device().is_cpu() && x.scalar_type() == torch::kFloat32) {
      return at::mkldnn_convolution(x, w, bias, {pad, pad}, {1, 1}, {1, 1}, 1);
    }
    return at::conv2d(x, w, bias, 1, pad);
  }

  // 5x5 weights -> the taps seen by output parity (a, b) = 00, 01, 10, 11:
  // 3x3, 3x2, 2x3, 2x2 kernels.
  static std::vector<torch::Tensor> SplitKernel(const torch::Tensor& w) {
    const auto even = torch::tensor({0, 2, 4}, torch::kLong);
    const auto odd = torch::tensor({1, 3}, torch::kLong);
    std::vector<torch::Tensor> kernels;
    for (int a = 0; a < 2; ++a) {
      for (int b = 0; b < 2; ++b) {
        kernels.push_back(
            w.index_select(2, a == 0 ? even : odd).index_select(3, b == 0 ? even : odd).contiguous());
      }
    }
    return kernels;
  }

  std::vector<nn::Conv2d> convs_;
  std::vector<nn::BatchNorm2d> bns_;
  std::vector<torch::Tensor> kernels_;  // precomputed (inference); empty when live_
  std::vector<torch::Tensor> packed_kernels_;  // the same in oneDNN's blocked layout
  torch::Tensor bias_;
  bool folded_ = false;
  bool live_ = false;
};

// torchvision BasicBlock (expansion 1) or Bottleneck (expansion 4, stride on
// the 3x3 conv), names conv1/bn1/conv2/bn2[/conv3/bn3]/downsample.{0,1}.
class BlockImpl : public nn::Module {
 public:
  BlockImpl(int64_t in, int64_t planes, int64_t stride, bool bottleneck)
      : bottleneck_(bottleneck) {
    const int64_t out = planes * (bottleneck ? 4 : 1);
    if (bottleneck) {
      cb_.emplace_back(register_module("conv1", MakeConv(in, planes, 1, 1, 0)),
                       register_module("bn1", nn::BatchNorm2d(planes)));
      cb_.emplace_back(register_module("conv2", MakeConv(planes, planes, 3, stride, 1)),
                       register_module("bn2", nn::BatchNorm2d(planes)));
      cb_.emplace_back(register_module("conv3", MakeConv(planes, out, 1, 1, 0)),
                       register_module("bn3", nn::BatchNorm2d(out)));
    } else {
      cb_.emplace_back(register_module("conv1", MakeConv(in, planes, 3, stride, 1)),
                       register_module("bn1", nn::BatchNorm2d(planes)));
      cb_.emplace_back(register_module("conv2", MakeConv(planes, planes, 3, 1, 1)),
                       register_module("bn2", nn::BatchNorm2d(planes)));
    }
    if (stride != 1 || in != out) {
      nn::Conv2d conv = MakeConv(in, out, 1, stride, 0);
      nn::BatchNorm2d bn(out);
      register_module("downsample", nn::Sequential(conv, bn));
      downsample_ = ConvBn(conv, bn);
      has_downsample_ = true;
    }
  }

  torch::Tensor forward(const torch::Tensor& x) {
    torch::Tensor out = x;
    for (size_t i = 0; i < cb_.size(); ++i) {
      out = cb_[i].Forward(out);
      if (i + 1 < cb_.size()) out = torch::relu(out);
    }
    out = out + (has_downsample_ ? downsample_.Forward(x) : x);
    return torch::relu(out);
  }

  void Fold(bool onednn_pack) {
    for (auto& cb : cb_) cb.Fold(false, onednn_pack);
    if (has_downsample_) downsample_.Fold(false, onednn_pack);
  }

  EncoderBlock Folded() const {
    EncoderBlock block;
    for (const auto& cb : cb_) block.convs.push_back(cb.Folded());
    block.has_downsample = has_downsample_;
    if (has_downsample_) block.downsample = downsample_.Folded();
    return block;
  }

 private:
  bool bottleneck_;
  std::vector<ConvBn> cb_;
  ConvBn downsample_;
  bool has_downsample_ = false;
};
TORCH_MODULE(Block);

// One decoder layer: halves the channels, doubles the resolution.
class DecoderLayerImpl : public nn::Module {
 public:
  DecoderLayerImpl(const std::string& type, int64_t in) : type_(type) {
    const int64_t out = in / 2;
    if (type == "deconv2" || type == "deconv3") {
      const int64_t k = type == "deconv2" ? 2 : 3;
      auto deconv = register_module(
          type, nn::ConvTranspose2d(nn::ConvTranspose2dOptions(in, out, k)
                                        .stride(2)
                                        .padding((k - 1) / 2)
                                        .output_padding(k % 2)
                                        .bias(false)));
      main_ = ConvBn(deconv, register_module("batchnorm", nn::BatchNorm2d(out)));
    } else if (type == "upconv") {
      auto conv = register_module("conv", MakeConv(in, out, 5, 1, 2));
      auto bn = register_module("batchnorm", nn::BatchNorm2d(out));
      main_ = ConvBn(conv, bn);
      fast_ = FastUnpoolConv5({conv}, {bn});
    } else if (type == "upproj") {
      auto upper = register_module("upper_branch", std::make_shared<nn::Module>());
      auto conv1 = upper->register_module("conv1", MakeConv(in, out, 5, 1, 2));
      auto bn1 = upper->register_module("batchnorm1", nn::BatchNorm2d(out));
      auto conv2 = upper->register_module("conv2", MakeConv(out, out, 3, 1, 1));
      auto bn2 = upper->register_module("batchnorm2", nn::BatchNorm2d(out));
      auto bottom = register_module("bottom_branch", std::make_shared<nn::Module>());
      auto conv = bottom->register_module("conv", MakeConv(in, out, 5, 1, 2));
      auto bn = bottom->register_module("batchnorm", nn::BatchNorm2d(out));
      main_ = ConvBn(conv1, bn1);
      upper2_ = ConvBn(conv2, bn2);
      bottom_ = ConvBn(conv, bn);
      fast_ = FastUnpoolConv5({conv1, conv}, {bn1, bn});
    } else {
      throw Error("decoder '" + type + "' is not one of deconv2, deconv3, upconv, upproj");
    }
  }

  torch::Tensor forward(const torch::Tensor& x) {
    if (type_ == "deconv2" || type_ == "deconv3") return torch::relu(main_.Forward(x));
    if (type_ == "upconv") {
      return torch::relu(use_fast_ ? fast_.Forward(x)[0] : main_.Forward(Unpool(x)));
    }
    torch::Tensor upper, bottom;
    if (use_fast_) {
      auto parts = fast_.Forward(x);
      upper = parts[0];
      bottom = parts[1];
    } else {
      torch::Tensor u = Unpool(x);
      upper = main_.Forward(u);
      bottom = bottom_.Forward(u);
    }
    upper = upper2_.Forward(torch::relu(upper));
    return torch::relu(upper + bottom);
  }

  void Prepare(bool fold_batchnorm, bool fast_upproj) {
    use_fast_ = fast_upproj && (type_ == "upconv" || type_ == "upproj");
    if (fold_batchnorm) {
      main_.Fold();
      if (type_ == "upproj") {
        upper2_.Fold(/*channels_last=*/use_fast_);  // fed by the channels-last fast form
        bottom_.Fold();
      }
    }
    if (use_fast_) fast_.Prepare(fold_batchnorm);
  }

  void UseFastUpprojForTraining() {
    use_fast_ = type_ == "upconv" || type_ == "upproj";
    if (use_fast_) fast_.PrepareLive();
  }

 private:
  std::string type_;
  ConvBn main_;    // deconv / conv / upper conv1
  ConvBn upper2_;  // upproj upper conv2
  ConvBn bottom_;  // upproj bottom conv
  FastUnpoolConv5 fast_;
  bool use_fast_ = false;
};
TORCH_MODULE(DecoderLayer);

// The 3x3 head (C -> 1 channel, padding 1) as a 1x1 conv to one plane per
// kernel tap, then the taps' planes summed with their shifts. oneDNN runs a
// 1-output-channel 3x3 conv far below its usual rate (16 x 128 x 160:
// 0.5 ms channels-last, ~7 ms NCHW; this form 0.23 ms, 1 thread).
// taps: [9, C, 1, 1], row 3 * ky + kx = the head's weight at (ky, kx).
torch::Tensor HeadByTaps(const torch::Tensor& x, const torch::Tensor& taps) {
  const torch::Tensor planes =
      at::mkldnn_convolution(x.contiguous(at::MemoryFormat::ChannelsLast), taps, {}, {0, 0},
                             {1, 1}, {1, 1}, 1)
          .contiguous();
  const int64_t h = x.size(2), w = x.size(3);
  torch::Tensor out = torch::zeros({x.size(0), 1, h, w}, x.options());
  for (int ky = 0; ky < 3; ++ky) {
    for (int kx = 0; kx < 3; ++kx) {
      // out[y][x] += plane(ky, kx)[y + ky - 1][x + kx - 1], inside the image.
      const int64_t oy = ky - 1, ox = kx - 1, rows = h - std::abs(oy), cols = w - std::abs(ox);
      if (rows <= 0 || cols <= 0) continue;
      out.narrow(2, std::max<int64_t>(0, -oy), rows)
          .narrow(3, std::max<int64_t>(0, -ox), cols)
          .add_(planes.narrow(1, 3 * ky + kx, 1)
                    .narrow(2, std::max<int64_t>(0, oy), rows)
                    .narrow(3, std::max<int64_t>(0, ox), cols));
    }
  }
  return out;
}

std::string ShapeText(c10::IntArrayRef shape) {
  std::ostringstream s;
  s << "[";
  for (size_t i = 0; i < shape.size(); ++i) s << (i ? ", " : "") << shape[i];
  s << "]";
  return s.str();
}

}  // namespace

struct SparseToDenseNetImpl::Impl {
  nn::Conv2d depthwise{nullptr};  // "depthwise" first layer only
  ConvBn stem;
  std::vector<Block> blocks;
  std::vector<size_t> layer_last_block;  // index in blocks of each ResNet layer's last block
  ConvBn bottleneck;
  std::vector<DecoderLayer> decoder;
  std::vector<nn::Conv2d> skips;  // decoder_skips: 1x1 projections, decoder layer order
  nn::Conv2d conv3{nullptr};
  bool onednn = false;  // encoder on LibTorch's oneDNN-layout tensors (PrepareForInference)
  std::shared_ptr<OneDnnEncoder> encoder;  // or on our own oneDNN primitives
  torch::Tensor head_taps;  // conv3 for HeadByTaps; undefined: conv3 as a module
};

SparseToDenseNetImpl::SparseToDenseNetImpl(const ModelSpec& spec)
    : spec_(spec), impl_(std::make_shared<Impl>()) {
  spec_.Check();
  const int64_t in_channels = spec_.InputChannels();
  nn::BatchNorm2d bn1(64);
  if (spec_.first_layer == "depthwise") {
    // Depthwise separable 7x7/2: one 7x7 filter per input channel, then 1x1.
    auto conv1 = register_module("conv1", std::make_shared<nn::Module>());
    impl_->depthwise = conv1->register_module(
        "depthwise", MakeConv(in_channels, in_channels, 7, 2, 3, in_channels));
    auto pointwise = conv1->register_module("pointwise", MakeConv(in_channels, 64, 1, 1, 0));
    impl_->stem = ConvBn(pointwise, register_module("bn1", bn1));
  } else {
    impl_->stem = ConvBn(register_module("conv1", MakeConv(in_channels, 64, 7, 2, 3)),
                         register_module("bn1", bn1));
  }

  const bool bottleneck = spec_.encoder_layers >= 50;
  const std::vector<int> counts = spec_.encoder_layers == 18 ? std::vector<int>{2, 2, 2, 2}
                                                             : std::vector<int>{3, 4, 6, 3};
  const int expansion = bottleneck ? 4 : 1;
  int64_t channels = 64;
  for (int layer = 0; layer < 4; ++layer) {
    const int64_t planes = 64 << layer;
    nn::Sequential seq;
    for (int b = 0; b < counts[layer]; ++b) {
      Block block(channels, planes, (b == 0 && layer > 0) ? 2 : 1, bottleneck);
      seq->push_back(block);
      impl_->blocks.push_back(block);
      channels = planes * expansion;
    }
    register_module("layer" + std::to_string(layer + 1), seq);
    impl_->layer_last_block.push_back(impl_->blocks.size() - 1);
  }
  // 512 (ResNet-18/34) or 2048 (ResNet-50) -> half.
  impl_->bottleneck = ConvBn(register_module("conv2", MakeConv(channels, channels / 2, 1, 1, 0)),
                             register_module("bn2", nn::BatchNorm2d(channels / 2)));
  auto decoder = register_module("decoder", std::make_shared<nn::Module>());
  int64_t decoder_channels = channels / 2;
  for (int layer = 0; layer < 4; ++layer) {
    DecoderLayer d(spec_.decoder, decoder_channels);
    decoder->register_module("layer" + std::to_string(layer + 1), d);
    impl_->decoder.push_back(d);
    decoder_channels /= 2;
    if (spec_.decoder_skips) {
      // Decoder layer 1 (1/16) meets ResNet layer3, ..., layer 4 (1/2) the stem.
      const int64_t skip_channels = layer == 3 ? 64 : (256 >> layer) * expansion;
      impl_->skips.push_back(decoder->register_module(
          "skip" + std::to_string(layer + 1),
          nn::Conv2d(nn::Conv2dOptions(skip_channels, decoder_channels, 1).bias(true))));
    }
  }
  // Several fills in, residual out: the head also predicts the gate(s) between
  // them (model_spec.h, predict_residual): 2 channels for two fills, 4 for four.
  const int64_t head_channels = spec_.predict_residual ? spec_.DepthChannels() : 1;
  impl_->conv3 = register_module("conv3", MakeConv(decoder_channels, head_channels, 3, 1, 1));

  // The authors' init: N(0, sqrt(2 / n)), n = k*k*out (conv) or k*k*in
  // (transposed conv); BN weight 1, bias 0 (LibTorch's default).
  torch::NoGradGuard no_grad;
  for (auto& m : modules(/*include_self=*/false)) {
    if (auto* conv = m->as<nn::Conv2d>()) {
      const auto k = *conv->options.kernel_size();
      const double n = double(k[0] * k[1] * conv->options.out_channels());
      conv->weight.normal_(0, std::sqrt(2.0 / n));
    } else if (auto* deconv = m->as<nn::ConvTranspose2d>()) {
      const auto k = *deconv->options.kernel_size();
      const double n = double(k[0] * k[1] * deconv->options.in_channels());
      deconv->weight.normal_(0, std::sqrt(2.0 / n));
    }
  }
  // A residual net starts as the identity on its pre-filled depth input.
  if (spec_.predict_residual) impl_->conv3->weight.zero_();
  // Skips start closed (the paper's decoder) and open as training finds them
  // useful: random ones make the first SGD steps at lr 0.01 diverge.
  for (auto& skip : impl_->skips) {
    skip->weight.zero_();
    skip->bias.zero_();
  }
}

torch::Tensor SparseToDenseNetImpl::forward(torch::Tensor x) {
  return Forward(x, spec_.output_height, spec_.output_width);
}

torch::Tensor SparseToDenseNetImpl::Forward(torch::Tensor x, int64_t output_height,
                                            int64_t output_width) {
  if (x.dim() != 4 || x.size(1) != spec_.InputChannels()) {
    throw Error("network input has shape " + ShapeText(x.sizes()) + " but modality '" +
                spec_.modality + "' needs N x " + std::to_string(spec_.InputChannels()) +
                " x H x W");
  }
  if (!(spec_.normalise_depth_to > 0)) return ForwardLayers(x, output_height, output_width);
  const torch::Tensor scale = DepthNormalisation(x);
  const int64_t rgb = spec_.RgbChannels(), depth = spec_.DepthChannels();
  std::vector<torch::Tensor> parts;
  if (rgb > 0) parts.push_back(x.narrow(1, 0, rgb));
  parts.push_back(x.narrow(1, rgb, depth) / scale);
  if (x.size(1) > rgb + depth) parts.push_back(x.narrow(1, rgb + depth, x.size(1) - rgb - depth));
  return ForwardLayers(torch::cat(parts, 1), output_height, output_width) * scale;
}

torch::Tensor SparseToDenseNetImpl::DepthNormalisation(const torch::Tensor& x) const {
  // The first depth channel: the samples, or their dense fill.
  torch::NoGradGuard no_grad;
  const torch::Tensor depth = x.narrow(1, spec_.RgbChannels(), 1);
  const torch::Tensor has = (depth > 0).to(depth.scalar_type());
  const torch::Tensor count = has.sum({1, 2, 3}, /*keepdim=*/true);
  const torch::Tensor mean = (depth * has).sum({1, 2, 3}, /*keepdim=*/true) / count.clamp_min(1);
  const double reference = spec_.normalise_depth_to * spec_.depth_scale;  // in network units
  return torch::where(mean > 0, mean / reference, torch::ones_like(mean));
}

torch::Tensor SparseToDenseNetImpl::ForwardLayers(torch::Tensor x, int64_t output_height,
                                                  int64_t output_width) {
  // The pre-filled depth channel(s), before any channel dropout touches them.
  const int64_t depth_channels = spec_.DepthChannels();
  const torch::Tensor prefilled = spec_.predict_residual
                                      ? x.narrow(1, spec_.RgbChannels(), depth_channels)
                                      : torch::Tensor();
  if (spec_.first_layer == "chandrop" && is_training()) {
    torch::Tensor keep = torch::bernoulli(
        torch::full({x.size(0), x.size(1), 1, 1}, 1.0 - kChannelDropoutP, x.options()));
    x = x * keep;
  }
  if (impl_->depthwise) x = impl_->depthwise->forward(x);
  // decoder_skips: encoder features at 1/2 (stem), 1/4, 1/8, 1/16 (layers 1-3).
  std::vector<torch::Tensor> features;
  const auto keep = [&](const torch::Tensor& f) {
    if (!impl_->skips.empty()) features.push_back(f.is_mkldnn() ? f.to_dense() : f);
  };
  if (impl_->encoder) {
    x = impl_->encoder->Forward(x, &features);
  } else {
    if (impl_->onednn) x = x.contiguous().to_mkldnn();
    x = torch::relu(impl_->stem.Forward(x));
    keep(x);
    x = torch::max_pool2d(x, {3, 3}, {2, 2}, {1, 1});
    for (size_t b = 0; b < impl_->blocks.size(); ++b) {
      x = impl_->blocks[b]->forward(x);
      const size_t kept = features.size();  // 0 without skips; 1..3: ResNet layer `kept` is next
      if (kept >= 1 && kept < 4 && b == impl_->layer_last_block[kept - 1]) keep(x);
    }
    x = impl_->bottleneck.Forward(x);
    if (x.is_mkldnn()) x = x.to_dense();
  }
  for (size_t i = 0; i < impl_->decoder.size(); ++i) {
    x = impl_->decoder[i]->forward(x);
    if (impl_->skips.empty()) continue;
    // Each encoder level is ceil(previous / 2), so the doubled decoder map
    // covers it: crop to the feature's size (top-left, where unpooling puts
    // its values) and add its projection.
    const torch::Tensor& f = features[features.size() - 1 - i];
    x = x.narrow(2, 0, f.size(2)).narrow(3, 0, f.size(3)) + impl_->skips[i]->forward(f);
  }
  x = impl_->head_taps.defined() ? HeadByTaps(x, impl_->head_taps) : impl_->conv3->forward(x);
  namespace F = torch::nn::functional;
  const auto to_output = F::InterpolateFuncOptions()
                             .size(std::vector<int64_t>{output_height, output_width})
                             .mode(torch::kBilinear)
                             .align_corners(true);
  x = F::interpolate(x, to_output);
  if (!prefilled.defined()) return x;
  const bool same_size = prefilled.size(2) == output_height && prefilled.size(3) == output_width;
  const torch::Tensor fill = same_size ? prefilled : F::interpolate(prefilled, to_output);
  if (depth_channels == 1) return x + fill;
  const torch::Tensor bilateral = fill.narrow(1, 0, 1), delaunay = fill.narrow(1, 1, 1);
  const torch::Tensor correction = x.narrow(1, 1, 1);
  if (depth_channels == 2) {  // delaunay + sigmoid(gate) * (bilateral - delaunay) + correction
    return delaunay + torch::sigmoid(x.narrow(1, 0, 1)) * (bilateral - delaunay) + correction;
  }
  // Four fills: softmax(gate, 0, a - k, b - k) . (bilateral, delaunay, min, max) + correction.
  const torch::Tensor logits = torch::cat(
      {x.narrow(1, 0, 1), torch::zeros_like(correction),
       x.narrow(1, 2, 2) - ModelSpec::kMinMaxLogitOffset},
      1);
  return (torch::softmax(logits, 1) * fill).sum(1, /*keepdim=*/true) + correction;
}

void SparseToDenseNetImpl::UseFastUpprojForTraining() {
  for (auto& layer : impl_->decoder) layer->UseFastUpprojForTraining();
}

void SparseToDenseNetImpl::PrepareForInference(bool fold_batchnorm, bool fast_upproj,
                                               InferenceEncoder encoder) {
  eval();
  // kAtenOneDnn: the encoder stays in oneDNN's blocked layout from the stem
  // to the bottleneck: convs (weights reordered once, ConvBn::Fold), ReLU,
  // max pool and the residual adds all run there, no activation reorders.
  // kOneDnn: the same on our own primitives (onednn_encoder.h), Winograd and
  // fused ReLU / residual adds; LibTorch's form where oneDNN is missing.
  impl_->onednn = encoder != InferenceEncoder::kAten && fold_batchnorm && at::hasMKLDNN();
  impl_->encoder.reset();
  impl_->head_taps = torch::Tensor();
  if (impl_->onednn && impl_->conv3->options.out_channels() == 1) {  // HeadByTaps: one output
    torch::NoGradGuard no_grad;
    const torch::Tensor w = impl_->conv3->weight[0];  // [C, 3, 3]
    impl_->head_taps = w.permute({1, 2, 0})
                           .reshape({9, w.size(0), 1, 1})
                           .contiguous(at::MemoryFormat::ChannelsLast);
  }
  const bool own_encoder =
      encoder == InferenceEncoder::kOneDnn && fold_batchnorm && OneDnnEncoderAvailable();
  if (fold_batchnorm) {
    const bool pack = impl_->onednn && !own_encoder;  // LibTorch's oneDNN tensors only
    impl_->stem.Fold(false, pack);
    for (auto& block : impl_->blocks) block->Fold(pack);
    impl_->bottleneck.Fold(false, pack);
  }
  for (auto& layer : impl_->decoder) layer->Prepare(fold_batchnorm, fast_upproj);
  if (own_encoder) {
    EncoderLayers layers;
    layers.stem = impl_->stem.Folded();
    for (auto& block : impl_->blocks) layers.blocks.push_back(block->Folded());
    layers.bottleneck = impl_->bottleneck.Folded();
    if (!impl_->skips.empty()) {  // the features Forward's skips add, coarsest last
      layers.taps = {-1};
      for (int layer = 0; layer < 3; ++layer) layers.taps.push_back(int(impl_->layer_last_block[layer]));
    }
    impl_->encoder = std::make_shared<OneDnnEncoder>(std::move(layers));
  }
}

cv::Mat PrefillDepth(const ModelSpec& spec, const cv::Mat& rgb, const cv::Mat& sparse_m) {
  if (spec.depth_prefill == "nearest") return internal::FillNearest(sparse_m);
  if (spec.depth_prefill == "delaunay") return internal::FillDelaunay(sparse_m);
  if (spec.depth_prefill == "bilateral") return internal::FillBilateral(rgb, sparse_m);
  if (spec.HasFillPair()) {
    const cv::Mat nearest = internal::FillNearest(sparse_m);  // both extrapolate with it
    std::vector<cv::Mat> fills{internal::FillBilateral(rgb, sparse_m, nearest),
                               internal::FillDelaunay(sparse_m, nearest)};
    if (spec.DepthChannels() == 4) {  // + "+minmax"
      fills.resize(4);
      internal::FillWindowMinMax(sparse_m, fills[1], fills[2], fills[3]);
    }
    cv::Mat all;
    cv::merge(fills, all);
    return all;
  }
  return sparse_m;
}

torch::Tensor MakeInputTensor(const ModelSpec& spec, const cv::Mat& rgb, const cv::Mat& sparse_m,
                              const cv::Mat& prefilled_m) {
  const cv::Size size = spec.UsesRgb() ? rgb.size() : sparse_m.size();
  if (spec.UsesRgb()) {
    Require(!rgb.empty() && rgb.type() == CV_8UC3,
            "network input: modality '" + spec.modality + "' needs an RGB image of type CV_8UC3");
  }
  if (spec.UsesDepth()) {
    Require(!sparse_m.empty() && sparse_m.type() == CV_32F,
            "network input: modality '" + spec.modality + "' needs sparse depth of type CV_32F");
    Require(sparse_m.size() == size, "network input: sparse depth is " +
                                         std::to_string(sparse_m.cols) + "x" +
                                         std::to_string(sparse_m.rows) + " but the RGB image is " +
                                         std::to_string(size.width) + "x" +
                                         std::to_string(size.height));
  }
  const int64_t h = size.height, w = size.width, plane = h * w;
  torch::Tensor t = torch::empty({1, spec.InputChannels(), h, w}, torch::kFloat32);
  float* data = t.data_ptr<float>();
  if (spec.UsesRgb()) {
    float scale[3], offset[3];  // (v / 255 - mean) / std = v * scale + offset
    for (int c = 0; c < 3; ++c) {
      scale[c] = float(1.0 / (255.0 * spec.rgb_std[c]));
      offset[c] = float(-spec.rgb_mean[c] / spec.rgb_std[c]);
    }
    for (int y = 0; y < h; ++y) {
      const uint8_t* p = rgb.ptr<uint8_t>(y);
      for (int x = 0; x < w; ++x) {
        for (int c = 0; c < 3; ++c) data[c * plane + y * w + x] = p[3 * x + c] * scale[c] + offset[c];
      }
    }
  }
  if (spec.UsesDepth()) {
    const int k = spec.DepthChannels();  // interleaved in the Mat, planes in the tensor
    float* d = data + spec.RgbChannels() * plane;
    const float depth_scale = float(spec.depth_scale);
    const cv::Mat depth_m = prefilled_m.empty() ? PrefillDepth(spec, rgb, sparse_m) : prefilled_m;
    Require(depth_m.size() == size && depth_m.type() == CV_32FC(k),
            "network input: the pre-filled depth must be CV_32FC" + std::to_string(k) +
                " of the image's size");
    for (int y = 0; y < h; ++y) {
      const float* p = depth_m.ptr<float>(y);
      for (int x = 0; x < w; ++x) {
        for (int j = 0; j < k; ++j) {
          const float v = p[k * x + j];
          d[j * plane + y * w + x] = v > 0 ? v * depth_scale : 0.f;
        }
      }
    }
  }
  if (spec.sample_distance) {
    const cv::Mat distance = SampleDistance(sparse_m);
    float* d = data + (spec.InputChannels() - 1) * plane;
    for (int y = 0; y < h; ++y) std::copy_n(distance.ptr<float>(y), w, d + y * w);
  }
  return t;
}

cv::Mat SampleDistance(const cv::Mat& sparse_m) {
  const cv::Mat off_samples = ~(sparse_m > 0);  // 255 away from the samples (NaN included)
  if (cv::countNonZero(off_samples) == int(off_samples.total()))
    return cv::Mat(sparse_m.size(), CV_32F, cv::Scalar(ModelSpec::kSampleDistanceCap));
  cv::Mat distance;
  cv::distanceTransform(off_samples, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  cv::min(distance / internal::MeanSampleSpacing(sparse_m), ModelSpec::kSampleDistanceCap,
          distance);
  return distance;
}

cv::Mat ResizeSparseDepth(const cv::Mat& sparse_m, cv::Size size) {
  cv::Mat out(size, CV_32F, cv::Scalar(0));
  const double sx = double(size.width) / sparse_m.cols, sy = double(size.height) / sparse_m.rows;
  for (int y = 0; y < sparse_m.rows; ++y) {
    const float* p = sparse_m.ptr<float>(y);
    const int ty = std::min(size.height - 1, int(std::floor((y + 0.5) * sy)));
    for (int x = 0; x < sparse_m.cols; ++x) {
      if (!(p[x] > 0)) continue;
      const int tx = std::min(size.width - 1, int(std::floor((x + 0.5) * sx)));
      float& t = out.at<float>(ty, tx);
      if (t == 0 || p[x] < t) t = p[x];
    }
  }
  return out;
}

namespace {
double ResizeScale(const ModelSpec& spec, cv::Size size) {
  // Height to resize_height; enlarged further if the width would not cover the crop.
  double scale = double(spec.resize_height) / size.height;
  if (size.width * scale < spec.input_width) scale = double(spec.input_width) / size.width;
  if (size.height * scale < spec.input_height) scale = double(spec.input_height) / size.height;
  return scale;
}

cv::Size ResizedSize(double scale, cv::Size size) {
  return {std::max(1, int(std::lround(size.width * scale))),
          std::max(1, int(std::lround(size.height * scale)))};
}
}  // namespace

cv::Size ResizedFrameSize(const ModelSpec& spec, cv::Size frame) {
  return ResizedSize(ResizeScale(spec, frame), frame);
}

NetworkInput PrepareFrame(const ModelSpec& spec, const cv::Mat& rgb, const cv::Mat& sparse_m) {
  const cv::Size size = !rgb.empty() ? rgb.size() : sparse_m.size();
  Require(size.area() > 0, "PrepareFrame: empty frame");
  Require(rgb.empty() || sparse_m.empty() || rgb.size() == sparse_m.size(),
          "PrepareFrame: RGB and sparse depth differ in size");
  NetworkInput in;
  in.scale = ResizeScale(spec, size);
  const cv::Size resized = ResizedSize(in.scale, size);
  in.crop = cv::Rect((resized.width - spec.input_width) / 2,
                     (resized.height - spec.input_height) / 2, spec.input_width,
                     spec.input_height);
  if (!rgb.empty()) {
    cv::Mat r;
    cv::resize(rgb, r, resized, 0, 0, cv::INTER_LINEAR);
    in.rgb = r(in.crop).clone();
  }
  if (!sparse_m.empty()) {
    Require(sparse_m.type() == CV_32F, "PrepareFrame: sparse depth must be CV_32F");
    in.sparse_m = ResizeSparseDepth(sparse_m, resized)(in.crop).clone();
  }
  return in;
}

namespace {
// Parameters and buffers that go into the model file, in state-dict order.
std::vector<std::pair<std::string, torch::Tensor>> FileTensors(nn::Module& net) {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (const auto& p : net.named_parameters()) out.emplace_back(p.key(), p.value());
  for (const auto& b : net.named_buffers()) {
    if (b.key().size() >= 19 && b.key().compare(b.key().size() - 19, 19, "num_batches_tracked") == 0) {
      continue;
    }
    out.emplace_back(b.key(), b.value());
  }
  return out;
}
}  // namespace

void SaveModelFile(const std::string& path, SparseToDenseNet& net, bool fp16_storage,
                   const std::string& notes) {
  ModelFile file;
  file.spec = net->spec();
  file.notes = notes;
  torch::NoGradGuard no_grad;
  for (const auto& [name, value] : FileTensors(*net)) {
    torch::Tensor t = value.detach().to(torch::kCPU, torch::kFloat32).contiguous();
    ModelTensor mt;
    mt.name = name;
    mt.shape.assign(t.sizes().begin(), t.sizes().end());
    mt.values.assign(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
    file.tensors.push_back(std::move(mt));
  }
  WriteModelFile(path, file, fp16_storage);
}

namespace {
// Copies every tensor of `file` (read from `path`) into `net`, which must have
// exactly those names and shapes; the error names the first one that differs.
void CopyFileTensors(const std::string& path, const ModelFile& file, SparseToDenseNet& net) {
  const std::string arch = ArchitectureSummary(net->spec());
  std::map<std::string, const ModelTensor*> in_file;
  for (const ModelTensor& t : file.tensors) {
    if (!in_file.emplace(t.name, &t).second) ThrowFileError(path, "tensor " + t.name + " appears twice");
  }
  torch::NoGradGuard no_grad;
  for (auto& [name, value] : FileTensors(*net)) {
    auto it = in_file.find(name);
    if (it == in_file.end()) {
      ThrowFileError(path, "tensor " + name + " " + ShapeText(value.sizes()) +
                               " is missing, but the network (" + arch + ") needs it");
    }
    const ModelTensor& t = *it->second;
    if (c10::IntArrayRef(t.shape) != value.sizes()) {
      ThrowFileError(path, "tensor " + name + " has shape " + ShapeText(t.shape) +
                               " but the network (" + arch + ") expects " +
                               ShapeText(value.sizes()));
    }
    value.copy_(torch::from_blob(const_cast<float*>(t.values.data()), value.sizes(),
                                 torch::kFloat32));
    in_file.erase(it);
  }
  if (!in_file.empty()) {
    ThrowFileError(path, "tensor " + in_file.begin()->first + " " +
                             ShapeText(in_file.begin()->second->shape) +
                             " is not part of the network (" + arch + ")" +
                             (in_file.size() > 1
                                  ? " (and " + std::to_string(in_file.size() - 1) + " more)"
                                  : ""));
  }
}
}  // namespace

SparseToDenseNet LoadModelFile(const std::string& path) {
  ModelFile file = ReadModelFile(path);
  SparseToDenseNet net(file.spec);
  CopyFileTensors(path, file, net);
  net->eval();
  return net;
}

namespace {
ModelTensor& FileTensor(const std::string& path, ModelFile& file, const std::string& name,
                        const std::string& purpose) {
  auto t = std::find_if(file.tensors.begin(), file.tensors.end(),
                        [&](const ModelTensor& t) { return t.name == name; });
  if (t == file.tensors.end() || t->shape.size() != 4) {
    ThrowFileError(path, "has no 4-D tensor " + name + " " + purpose);
  }
  return *t;
}

// conv1.weight [64, C, 7, 7] -> [64, C + count, 7, 7], zeros inserted as input
// channels at..at + count - 1: the net then computes what the file's net
// computes, whatever those channels hold.
void InsertZeroInputChannels(const std::string& path, ModelFile& file, int64_t at, int64_t count,
                             const std::string& purpose) {
  ModelTensor& conv1 = FileTensor(path, file, "conv1.weight", purpose);
  const int64_t out = conv1.shape[0], in = conv1.shape[1], k = conv1.shape[2] * conv1.shape[3];
  std::vector<float> values(size_t(out * (in + count) * k), 0.f);
  for (int64_t o = 0; o < out; ++o) {
    const float* from = conv1.values.data() + o * in * k;
    float* to = values.data() + o * (in + count) * k;
    std::copy_n(from, at * k, to);
    std::copy_n(from + at * k, (in - at) * k, to + (at + count) * k);
  }
  conv1.values = std::move(values);
  conv1.shape[1] = in + count;
}

// A gated pair's head [2, C, 3, 3] -> the four-fill head [4, C, 3, 3]: the
// window min / max logits start at zero, i.e. at -kMinMaxLogitOffset.
void AppendZeroHeadChannels(const std::string& path, ModelFile& file, int64_t count,
                            const std::string& purpose) {
  ModelTensor& conv3 = FileTensor(path, file, "conv3.weight", purpose);
  conv3.values.resize(conv3.values.size() / conv3.shape[0] * (conv3.shape[0] + count), 0.f);
  conv3.shape[0] += count;
}
}  // namespace

void LoadWeightsFromModelFile(const std::string& path, SparseToDenseNet& net) {
  ModelFile file = ReadModelFile(path);
  const ModelSpec& want = net->spec();
  // Net surgery: a model without the sample-distance channel starts one with
  // it (first_layer conv only; depthwise filters are per channel).
  const bool conv_stems = want.first_layer == "conv" && file.spec.first_layer == "conv";
  if (want.sample_distance && !file.spec.sample_distance && conv_stems) {
    InsertZeroInputChannels(path, file, file.spec.InputChannels(), 1,
                            "to add the sample_distance channel to");
    file.spec.sample_distance = true;
  }
  // ... and a gated pair starts a four-fill net (window min and max added).
  if (want.depth_prefill == "bilateral+delaunay+minmax" &&
      file.spec.depth_prefill == "bilateral+delaunay" && want.predict_residual &&
      file.spec.predict_residual && conv_stems) {
    const std::string purpose = "to add the window min / max fills to";
    InsertZeroInputChannels(path, file, file.spec.RgbChannels() + 2, 2, purpose);
    AppendZeroHeadChannels(path, file, 2, purpose);
    file.spec.depth_prefill = want.depth_prefill;
  }
  const std::string file_arch = ArchitectureSummary(file.spec);
  const std::string want_arch = ArchitectureSummary(want);
  if (file_arch != want_arch) {
    ThrowFileError(path, "holds a network (" + file_arch + ") that is not the one configured (" +
                             want_arch + ")");
  }
  if (file.spec.depth_scale != want.depth_scale) {
    ThrowFileError(path, "predicts depth in units of 1/" + std::to_string(file.spec.depth_scale) +
                             " m but the configured network uses 1/" +
                             std::to_string(want.depth_scale) + " m (model.depth_scale)");
  }
  CopyFileTensors(path, file, net);
}

}  // namespace s2d::net
