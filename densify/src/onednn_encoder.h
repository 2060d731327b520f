#pragma once
// The ResNet encoder of the Sparse-to-Dense network (stem conv, max pool,
// residual blocks, 1x1 bottleneck) run as our own oneDNN primitives, for
// inference with BN already folded into the convolutions. Compared with
// LibTorch's oneDNN tensors (which always pick the direct algorithm) this
// uses Winograd for the stride-1 3x3 convolutions (about 2x fewer
// multiply-adds, float error ~1e-6 relative per layer), fuses ReLU and the
// residual add into the convolution that precedes them, and adds in place.
// Internal header (LibTorch types; oneDNN stays in the .cc).
#include <torch/torch.h>

#include <memory>
#include <mutex>
#include <vector>

namespace s2d::net {

struct EncoderConv {
  torch::Tensor weight;  // [out, in, k, k] float32, BN folded, contiguous
  torch::Tensor bias;    // [out] float32
  int64_t stride = 1, padding = 0;
};

// A residual block: convs[0 .. n-2] each followed by ReLU; the last one's
// output plus the shortcut (downsample(x) or x itself), then ReLU.
struct EncoderBlock {
  std::vector<EncoderConv> convs;
  bool has_downsample = false;
  EncoderConv downsample;
};

struct EncoderLayers {
  EncoderConv stem;  // followed by ReLU and max pool 3x3, stride 2, padding 1
  std::vector<EncoderBlock> blocks;
  EncoderConv bottleneck;  // no ReLU
  // Intermediate outputs Forward also returns (decoder skips), in this
  // order: -1 = the stem's (after ReLU, before max pool), b = block b's.
  std::vector<int> taps;
};

// False when this build has no oneDNN (then the network keeps LibTorch's path).
bool OneDnnEncoderAvailable();

class OneDnnEncoder {
 public:
  explicit OneDnnEncoder(EncoderLayers layers);
  ~OneDnnEncoder();
  // x: N x C x H x W float32 on the CPU -> the bottleneck output, NCHW.
  // The primitives are built on the first call with an input shape (about
  // 1.5 s for ResNet-18, mostly the Winograd weight transform; kept for the
  // two most recent shapes, and weight layouts are shared between shapes).
  // Calls are serialised. features (when given) receives the taps' outputs,
  // NCHW, in the order of EncoderLayers::taps.
  torch::Tensor Forward(const torch::Tensor& x, std::vector<torch::Tensor>* features = nullptr);
  // How many of the convolutions run as Winograd (for tests and the bench).
  int WinogradConvs() const { return winograd_convs_; }

 private:
  struct Plan;
  struct Cache;
  EncoderLayers layers_;
  std::unique_ptr<Cache> cache_;
  std::mutex mutex_;
  int winograd_convs_ = 0;
};

}  // namespace s2d::net
