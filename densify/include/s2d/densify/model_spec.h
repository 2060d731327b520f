#pragma once
// Architecture and preprocessing of a Sparse-to-Dense network. A model file
// carries one of these, so `--model M` is all a user passes.
#include <string>
#include <vector>

namespace s2d {

struct ModelSpec {
  std::string modality = "rgbd";     // "rgb", "rgbd" or "d"
  int encoder_layers = 18;           // ResNet depth: 18, 34 or 50
  std::string first_layer = "conv";  // "conv", "depthwise" (separable) or "chandrop"
  std::string decoder = "upproj";    // "deconv2", "deconv3", "upconv" or "upproj"
  int input_height = 228;            // px, network input (after resize + centre crop)
  int input_width = 304;             // px
  int output_height = 228;           // px, bilinear upsampling target of the head
  int output_width = 304;            // px
  // Input preprocessing: the frame is resized so that its height becomes
  // resize_height (aspect kept), then centre-cropped to input size.
  int resize_height = 240;                              // px (NYU: 480 -> 240)
  std::vector<double> rgb_mean = {0.485, 0.456, 0.406};  // on RGB in [0, 1]
  std::vector<double> rgb_std = {0.229, 0.224, 0.225};
  double depth_scale = 1.0;  // network depth units per metre (input and output)
  // What the depth channel holds. "none" is the paper: the samples, 0
  // elsewhere. "nearest" / "delaunay" / "bilateral" (rgbd only) pre-fill it
  // with that classical fill of the samples (densify/src/fills), so that a
  // network trained from
  // scratch on a small budget starts from a dense guess instead of having to
  // learn to spread 0.3 % of pixels over the image.
  // "bilateral+delaunay" (rgbd only, not in the paper) gives the network two
  // depth channels, the bilateral fill then the Delaunay fill: they fail in
  // different places (bilateral copies texture into depth and is biased on
  // slanted planes, Delaunay blurs depth edges), see predict_residual.
  // "bilateral+delaunay+minmax" (rgbd only, not in the paper) adds two more:
  // the nearest and the farthest sample depth within one sample spacing
  // (FillWindowMinMax in densify/src/fills), the foreground's and the
  // background's depth at a depth edge, where both fills are wrong.
  std::string depth_prefill = "none";
  // Output = network + the pre-filled depth channel: the network predicts a
  // correction to the classical fill (its last conv starts at zero, so an
  // untrained net equals the fill). Needs depth_prefill != "none". With
  // "bilateral+delaunay" the head has two channels, a gate g and a correction
  // c: output = delaunay + sigmoid(g) * (bilateral - delaunay) + c, so the
  // untrained net is the mean of the two fills and training learns, per
  // pixel, which fill to trust. With "bilateral+delaunay+minmax" the head has
  // four: g, c and logits a, b for the window min and max: output = softmax(g,
  // 0, a - k, b - k) . (bilateral, delaunay, min, max) + c, k =
  // kMinMaxLogitOffset, so an untrained net is close to the pair's mean and
  // training learns where to snap to the foreground or the background.
  bool predict_residual = false;
  static constexpr float kMinMaxLogitOffset = 3.f;
  // Not in the paper: each decoder layer's output gets the encoder feature of
  // the same resolution added (1x1 conv projection "decoder.skipN"), as in
  // Ma et al.'s later self-supervised sparse-to-dense network. The paper's
  // decoder sees only the 1/32 bottleneck, so it cannot place a sharp
  // correction on an image edge; with skips it can.
  bool decoder_skips = false;
  // Not in the paper: one more input channel, after the depth channel(s):
  // each pixel's distance to the nearest sample, in units of the mean sample
  // spacing sqrt(pixels / samples), capped at kSampleDistanceCap. Pre-filled
  // channels hide where the samples are, yet both fills are exact there and
  // drift away from them, so the gate needs this to know whom to trust.
  bool sample_distance = false;
  static constexpr float kSampleDistanceCap = 3.f;
  // Not in the paper: > 0 makes the network see relative depth only. Per
  // frame, its depth channels are divided by one factor that maps the mean of
  // the first one (over the pixels that have depth) to this many metres, and
  // the prediction is multiplied by it. The net is then scale-equivariant:
  // samples s times farther give a depth map s times farther. A monocular
  // VO's depth has no absolute scale of its own, and a net trained on one
  // room's depth range cannot learn that range as a prior and impose it on a
  // closer or farther scene. 0 = off (absolute depth in and out, as in the
  // paper).
  double normalise_depth_to = 0;

  template <class V>
  void VisitFields(V& v) {
    v("modality", modality);
    v("encoder_layers", encoder_layers);
    v("first_layer", first_layer);
    v("decoder", decoder);
    v("input_height", input_height);
    v("input_width", input_width);
    v("output_height", output_height);
    v("output_width", output_width);
    v("resize_height", resize_height);
    v("rgb_mean", rgb_mean);
    v("rgb_std", rgb_std);
    v("depth_scale", depth_scale);
    v("depth_prefill", depth_prefill);
    v("predict_residual", predict_residual);
    v("decoder_skips", decoder_skips);
    v("sample_distance", sample_distance);
    v("normalise_depth_to", normalise_depth_to);
  }
  void Check() const;  // throws s2d::Error naming the bad field and value
  // Depth channels of the input: 2 for "bilateral+delaunay", 4 for
  // "bilateral+delaunay+minmax", else 1 (0 for rgb).
  int DepthChannels() const {
    if (!UsesDepth()) return 0;
    if (depth_prefill == "bilateral+delaunay") return 2;
    return depth_prefill == "bilateral+delaunay+minmax" ? 4 : 1;
  }
  // The first two depth channels are the bilateral and the Delaunay fill, the
  // ones the gated head blends ("bilateral+delaunay[+minmax]").
  bool HasFillPair() const { return DepthChannels() >= 2; }
  int InputChannels() const { return RgbChannels() + DepthChannels() + (sample_distance ? 1 : 0); }
  int RgbChannels() const { return UsesRgb() ? 3 : 0; }  // first in the input, then depth
  bool UsesRgb() const { return modality != "d"; }
  bool UsesDepth() const { return modality != "rgb"; }
};

}  // namespace s2d
