// ResNet encoder as oneDNN primitives (see onednn_encoder.h).
//
// Activations stay in oneDNN's nChw16c layout from the stem's output to the
// bottleneck's (every channel count is a multiple of 16); only the input
// (NCHW) and the output (NCHW) are reordered. Each convolution's weights are
// reordered once into the layout its primitive wants and shared by the plans
// of all input shapes that want the same layout.
#include "onednn_encoder.h"

#include <ATen/Parallel.h>

#include "s2d/core/error.h"

#ifdef S2D_HAVE_ONEDNN
#include <algorithm>
#include <oneapi/dnnl/dnnl.hpp>
#include <unordered_map>
#include <utility>
#endif

namespace s2d::net {

#ifdef S2D_HAVE_ONEDNN

namespace {

using dnnl::memory;
using Tag = memory::format_tag;
constexpr auto kF32 = memory::data_type::f32;

dnnl::engine& Engine() {
  static dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

// PyTorch's output size (floor); oneDNN checks the same formula with
// symmetric padding.
int64_t OutputSize(int64_t in, int64_t kernel, int64_t stride, int64_t pad) {
  return (in + 2 * pad - kernel) / stride + 1;
}

}  // namespace

struct OneDnnEncoder::Plan {
  std::vector<int64_t> input_shape, output_shape;
  dnnl::stream stream{Engine()};
  memory input, output;  // user NCHW buffers; handles set on every call
  std::vector<memory> tap_outputs;  // the same for EncoderLayers::taps
  std::vector<std::vector<int64_t>> tap_shapes;
  std::vector<std::pair<dnnl::primitive, std::unordered_map<int, memory>>> steps;
  int winograd_convs = 0;
  // One scratchpad for all steps (they run one after another), owned by the
  // plan: no allocation per call, and two encoders may run concurrently
  // whatever oneDNN's global-scratchpad build setting.
  size_t scratchpad_bytes = 0;
  std::vector<size_t> steps_with_scratchpad;
  // Reordered weights by convolution (build order) and layout, shared by the
  // plans of one encoder (OneDnnEncoder::Cache).
  std::vector<std::vector<std::pair<memory::desc, memory>>>* weight_cache = nullptr;
  size_t conv_index = 0;

  static dnnl::primitive_attr UserScratchpad() {
    dnnl::primitive_attr attr;
    attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
    return attr;
  }
  void NeedsScratchpad(const memory::desc& md) {
    scratchpad_bytes = std::max(scratchpad_bytes, md.get_size());
    steps_with_scratchpad.push_back(steps.size() - 1);
  }
  void AllocateScratchpad() {
    const memory scratchpad(
        {{int64_t(std::max<size_t>(scratchpad_bytes, 1))}, memory::data_type::u8, Tag::x},
        Engine());
    for (size_t i : steps_with_scratchpad) steps[i].second[DNNL_ARG_SCRATCHPAD] = scratchpad;
  }

  void Add(dnnl::primitive p, std::unordered_map<int, memory> args) {
    steps.emplace_back(std::move(p), std::move(args));
  }

  // src -> conv (+ residual already in `dst_init`, + ReLU) -> new memory
  // (or dst_init itself when it has the primitive's layout).
  memory Conv(const memory& src, const EncoderConv& c, bool relu, const memory* residual) {
    const memory::dims src_dims = src.get_desc().dims();
    const int64_t out = c.weight.size(0), k = c.weight.size(2);
    const memory::dims dst_dims = {src_dims[0], out,
                                   OutputSize(src_dims[2], k, c.stride, c.padding),
                                   OutputSize(src_dims[3], k, c.stride, c.padding)};
    const memory::desc dst_md(dst_dims, kF32, Tag::nChw16c);
    const memory::desc weight_any({out, c.weight.size(1), k, k}, kF32, Tag::any);
    const memory::desc bias_md({out}, kF32, Tag::x);
    dnnl::post_ops ops;
    if (residual) ops.append_sum(1.f);
    if (relu) ops.append_eltwise(1.f, dnnl::algorithm::eltwise_relu, 0.f, 0.f);
    dnnl::primitive_attr attr = UserScratchpad();
    attr.set_post_ops(ops);
    auto make = [&](dnnl::algorithm algorithm) {
      return dnnl::convolution_forward::primitive_desc(
          dnnl::convolution_forward::desc(
              dnnl::prop_kind::forward_inference, algorithm, src.get_desc(), weight_any, bias_md,
              dst_md, {c.stride, c.stride}, {c.padding, c.padding}, {c.padding, c.padding}),
          attr, Engine());
    };
    dnnl::convolution_forward::primitive_desc pd;
    bool winograd = false;
    if (k == 3 && c.stride == 1) {
      try {
        pd = make(dnnl::algorithm::convolution_winograd);
        winograd = true;
      } catch (const dnnl::error&) {
        // Not offered for this shape or CPU: the direct algorithm below.
      }
    }
    if (!winograd) pd = make(dnnl::algorithm::convolution_direct);
    winograd_convs += winograd;

    if (weight_cache->size() <= conv_index) weight_cache->resize(conv_index + 1);
    auto& cached = (*weight_cache)[conv_index++];
    memory weight;
    for (const auto& [md, m] : cached) {
      if (md == pd.weights_desc()) weight = m;
    }
    if (!weight) {
      memory user_weight({{out, c.weight.size(1), k, k}, kF32, Tag::oihw}, Engine(),
                         c.weight.data_ptr());
      weight = memory(pd.weights_desc(), Engine());
      dnnl::reorder(user_weight, weight).execute(stream, user_weight, weight);
      stream.wait();
      cached.emplace_back(pd.weights_desc(), weight);
    }
    memory bias(bias_md, Engine(), c.bias.data_ptr());

    memory dst;
    if (residual && residual->get_desc() == pd.dst_desc()) {
      dst = *residual;  // accumulate in place: the shortcut is not needed afterwards
    } else {
      dst = memory(pd.dst_desc(), Engine());
      if (residual) {
        Add(dnnl::reorder(*residual, dst), {{DNNL_ARG_FROM, *residual}, {DNNL_ARG_TO, dst}});
      }
    }
    Add(dnnl::convolution_forward(pd), {{DNNL_ARG_SRC, src},
                                        {DNNL_ARG_WEIGHTS, weight},
                                        {DNNL_ARG_BIAS, bias},
                                        {DNNL_ARG_DST, dst}});
    NeedsScratchpad(pd.scratchpad_desc());
    return dst;
  }

  // A reorder of `src` into a new user NCHW buffer (handle set per call).
  void AddOutput(const memory& src, memory* user, std::vector<int64_t>* shape) {
    const memory::dims dims = src.get_desc().dims();
    shape->assign(dims.begin(), dims.end());
    *user = memory({dims, kF32, Tag::nchw}, Engine(), DNNL_MEMORY_NONE);
    const dnnl::reorder::primitive_desc to_nchw(src, *user, UserScratchpad());
    Add(dnnl::reorder(to_nchw), {{DNNL_ARG_FROM, src}, {DNNL_ARG_TO, *user}});
    NeedsScratchpad(to_nchw.scratchpad_desc());
  }
  // Taps read as soon as they are written: a later block may accumulate in
  // place into the same memory.
  void AddTap(const memory& src) {
    tap_outputs.emplace_back();
    tap_shapes.emplace_back();
    AddOutput(src, &tap_outputs.back(), &tap_shapes.back());
  }

  memory MaxPool(const memory& src) {
    const memory::dims d = src.get_desc().dims();
    const memory::desc dst_md({d[0], d[1], OutputSize(d[2], 3, 2, 1), OutputSize(d[3], 3, 2, 1)},
                              kF32, Tag::nChw16c);
    const dnnl::pooling_forward::primitive_desc pd(
        dnnl::pooling_forward::desc(dnnl::prop_kind::forward_inference,
                                    dnnl::algorithm::pooling_max, src.get_desc(), dst_md, {2, 2},
                                    {3, 3}, {1, 1}, {1, 1}),
        UserScratchpad(), Engine());
    memory dst(pd.dst_desc(), Engine());
    Add(dnnl::pooling_forward(pd), {{DNNL_ARG_SRC, src}, {DNNL_ARG_DST, dst}});
    NeedsScratchpad(pd.scratchpad_desc());
    return dst;
  }
};

struct OneDnnEncoder::Cache {
  static constexpr size_t kMaxPlans = 2;
  std::vector<std::unique_ptr<Plan>> plans;  // most recently used first
  std::vector<std::vector<std::pair<memory::desc, memory>>> weights;
};

bool OneDnnEncoderAvailable() { return true; }

OneDnnEncoder::OneDnnEncoder(EncoderLayers layers)
    : layers_(std::move(layers)), cache_(std::make_unique<Cache>()) {
  auto check = [](const EncoderConv& c) {
    Require(c.weight.defined() && c.bias.defined() && c.weight.dim() == 4 &&
                c.weight.scalar_type() == torch::kFloat32 && c.weight.is_contiguous() &&
                c.bias.is_contiguous() && c.weight.size(2) == c.weight.size(3),
            "oneDNN encoder: a convolution is not folded float32 OIHW");
  };
  check(layers_.stem);
  check(layers_.bottleneck);
  for (const auto& b : layers_.blocks) {
    for (const auto& c : b.convs) check(c);
    if (b.has_downsample) check(b.downsample);
  }
  for (size_t i = 0; i < layers_.taps.size(); ++i) {
    Require(layers_.taps[i] >= -1 && layers_.taps[i] < int(layers_.blocks.size()) &&
                (i == 0 || layers_.taps[i] > layers_.taps[i - 1]),
            "oneDNN encoder: taps must be increasing block indices (-1 = stem)");
  }
}

OneDnnEncoder::~OneDnnEncoder() = default;

torch::Tensor OneDnnEncoder::Forward(const torch::Tensor& input,
                                     std::vector<torch::Tensor>* features) {
  Require(input.dim() == 4 && input.device().is_cpu() && input.scalar_type() == torch::kFloat32,
          "oneDNN encoder: input must be N x C x H x W float32 on the CPU");
  const torch::Tensor x = input.contiguous();
  std::lock_guard<std::mutex> lock(mutex_);
  // oneDNN runs on LibTorch's OpenMP pool: give this thread LibTorch's
  // thread count, as LibTorch's own ops do on first use in a thread.
  at::internal::lazy_init_num_threads();
  auto& plans = cache_->plans;
  const auto found = std::find_if(plans.begin(), plans.end(),
                                  [&](const auto& p) { return p->input_shape == x.sizes().vec(); });
  if (found != plans.end()) {
    std::rotate(plans.begin(), found, found + 1);
  } else {
    auto plan = std::make_unique<Plan>();
    plan->weight_cache = &cache_->weights;
    plan->input_shape = x.sizes().vec();
    const memory::dims in_dims(plan->input_shape.begin(), plan->input_shape.end());
    plan->input = memory({in_dims, kF32, Tag::nchw}, Engine(), DNNL_MEMORY_NONE);
    const auto tapped = [&](int index) {
      return std::find(layers_.taps.begin(), layers_.taps.end(), index) != layers_.taps.end();
    };
    memory cur = plan->Conv(plan->input, layers_.stem, /*relu=*/true, nullptr);
    if (tapped(-1)) plan->AddTap(cur);
    cur = plan->MaxPool(cur);
    for (size_t b = 0; b < layers_.blocks.size(); ++b) {
      const EncoderBlock& block = layers_.blocks[b];
      memory shortcut =
          block.has_downsample ? plan->Conv(cur, block.downsample, false, nullptr) : cur;
      memory y = cur;
      for (size_t i = 0; i + 1 < block.convs.size(); ++i) {
        y = plan->Conv(y, block.convs[i], /*relu=*/true, nullptr);
      }
      cur = plan->Conv(y, block.convs.back(), /*relu=*/true, &shortcut);
      if (tapped(int(b))) plan->AddTap(cur);
    }
    cur = plan->Conv(cur, layers_.bottleneck, /*relu=*/false, nullptr);
    plan->AddOutput(cur, &plan->output, &plan->output_shape);
    plan->AllocateScratchpad();
    winograd_convs_ = plan->winograd_convs;
    plans.insert(plans.begin(), std::move(plan));
    if (plans.size() > Cache::kMaxPlans) plans.pop_back();
  }
  Plan& plan = *plans.front();
  torch::Tensor y = torch::empty(plan.output_shape, x.options());
  plan.input.set_data_handle(x.data_ptr());
  plan.output.set_data_handle(y.data_ptr());
  std::vector<torch::Tensor> taps;
  for (size_t i = 0; i < plan.tap_outputs.size(); ++i) {
    taps.push_back(torch::empty(plan.tap_shapes[i], x.options()));
    plan.tap_outputs[i].set_data_handle(taps.back().data_ptr());
  }
  for (auto& [primitive, args] : plan.steps) primitive.execute(plan.stream, args);
  plan.stream.wait();
  if (features) *features = std::move(taps);
  return y;
}

#else  // no oneDNN in this build

struct OneDnnEncoder::Plan {};
struct OneDnnEncoder::Cache {};
bool OneDnnEncoderAvailable() { return false; }
OneDnnEncoder::OneDnnEncoder(EncoderLayers layers) : layers_(std::move(layers)) {
  throw Error("oneDNN encoder: this build has no oneDNN (install libdnnl-dev and reconfigure)");
}
OneDnnEncoder::~OneDnnEncoder() = default;
torch::Tensor OneDnnEncoder::Forward(const torch::Tensor&, std::vector<torch::Tensor>*) {
  return {};
}

#endif

}  // namespace s2d::net
