#include "detection/xnnpack_net.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <tuple>

#include <fmt/format.h>
#include <onnx/onnx_pb.h>
#include <pthreadpool.h>
#include <xnnpack.h>

namespace stagecap {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
// XNNPACK reads up to XNN_EXTRA_BYTES past the end of the tensors it is given.
constexpr size_t kExtraFloats = (XNN_EXTRA_BYTES + sizeof(float) - 1) / sizeof(float);

// XNNPACK's global set-up, once per process.
void InitializeXnnpack(const std::string& file) {
  static const xnn_status status = xnn_initialize(/*allocator=*/nullptr);
  if (status != xnn_status_success)
    throw std::runtime_error(fmt::format("{}: XNNPACK cannot run on this CPU (xnn_initialize {})",
                                         file, static_cast<int>(status)));
}

// A constant of the graph (ONNX initializer) as floats or integers.
struct Constant {
  std::vector<std::int64_t> dims;
  std::vector<float> f;
  std::vector<std::int64_t> i;
};

// An initializer's n values of type T: its raw bytes (little-endian, as
// ONNX stores them) or its typed field.
template <typename T, typename Field>
std::vector<T> ReadValues(const onnx::TensorProto& t, std::int64_t n, const Field& typed) {
  std::vector<T> out;
  const std::string& raw = t.raw_data();
  if (!raw.empty()) {
    if (raw.size() != static_cast<size_t>(n) * sizeof(T))
      throw std::runtime_error("initializer '" + t.name() + "': raw data of the wrong size");
    out.resize(n);
    std::memcpy(out.data(), raw.data(), raw.size());
  } else {
    out.assign(typed.begin(), typed.end());
  }
  if (static_cast<std::int64_t>(out.size()) != n)
    throw std::runtime_error("initializer '" + t.name() + "': wrong number of values");
  return out;
}

Constant ReadConstant(const onnx::TensorProto& t) {
  Constant c;
  c.dims.assign(t.dims().begin(), t.dims().end());
  std::int64_t n = 1;
  for (std::int64_t d : c.dims) n *= d;
  if (t.data_type() == onnx::TensorProto::FLOAT) {
    c.f = ReadValues<float>(t, n, t.float_data());
  } else if (t.data_type() == onnx::TensorProto::INT64) {
    c.i = ReadValues<std::int64_t>(t, n, t.int64_data());
  } else {
    throw std::runtime_error(fmt::format("initializer '{}': data type {} (float or int64 only)",
                                         t.name(), t.data_type()));
  }
  return c;
}

// A value of the graph as XNNPACK holds it: ONNX's logical dims, and for a
// 4-D tensor whether it is stored NHWC (logical NCHW) or as the ONNX
// row-major layout (after the outputs' Transpose(0, 2, 3, 1)).
struct Value {
  std::vector<std::int64_t> dims;
  bool nhwc = false;
  std::uint32_t id = XNN_INVALID_VALUE_ID;
};

std::vector<size_t> StoredDims(const Value& v) {
  if (v.nhwc) return {size_t(v.dims[0]), size_t(v.dims[2]), size_t(v.dims[3]), size_t(v.dims[1])};
  return std::vector<size_t>(v.dims.begin(), v.dims.end());
}

// Attribute lookups of one node.
struct Attributes {
  std::map<std::string, const onnx::AttributeProto*> by_name;
  explicit Attributes(const onnx::NodeProto& n) {
    for (const auto& a : n.attribute()) by_name[a.name()] = &a;
  }
  std::vector<std::int64_t> Ints(const std::string& name, std::vector<std::int64_t> def) const {
    const auto it = by_name.find(name);
    if (it == by_name.end()) return def;
    return std::vector<std::int64_t>(it->second->ints().begin(), it->second->ints().end());
  }
  std::int64_t Int(const std::string& name, std::int64_t def) const {
    const auto it = by_name.find(name);
    return it == by_name.end() ? def : it->second->i();
  }
  std::optional<float> Float(const std::string& name) const {
    const auto it = by_name.find(name);
    if (it == by_name.end()) return std::nullopt;
    return it->second->f();
  }
  std::string String(const std::string& name, const std::string& def) const {
    const auto it = by_name.find(name);
    return it == by_name.end() ? def : it->second->s();
  }
};

}  // namespace

struct XnnpackNet::Impl {
  std::string file;
  xnn_subgraph_t subgraph = nullptr;
  xnn_runtime_t runtime = nullptr;
  pthreadpool_t pool = nullptr;
  std::vector<std::vector<float>> static_data;  // filters and biases: live as long as the runtime
  int height = 0, width = 0, channels = 0;
  std::vector<std::vector<float>> outputs;  // per requested output
  std::vector<float> input;                 // the input with XNNPACK's read-past padding
  std::vector<size_t> output_sizes;         // outputs' elements (the buffers are padded too)
  ~Impl() {
    if (runtime) xnn_delete_runtime(runtime);
    if (subgraph) xnn_delete_subgraph(subgraph);
    if (pool) pthreadpool_destroy(pool);
  }
  void Check(xnn_status s, const onnx::NodeProto* node, const char* what) const {
    if (s == xnn_status_success) return;
    throw std::runtime_error(fmt::format(
        "{}: XNNPACK refused {}{} (status {})", file, what,
        node ? " of node '" + node->name() + "' (" + node->op_type() + ")" : std::string(),
        static_cast<int>(s)));
  }
  std::uint32_t Define(const Value& v, const void* data, std::uint32_t external_id,
                       std::uint32_t flags, const onnx::NodeProto* node) {
    const std::vector<size_t> dims = StoredDims(v);
    std::uint32_t id = XNN_INVALID_VALUE_ID;
    Check(xnn_define_tensor_value(subgraph, xnn_datatype_fp32, dims.size(), dims.data(), data,
                                  external_id, flags, &id),
          node, "a tensor");
    return id;
  }
};

XnnpackNet::XnnpackNet(const std::filesystem::path& onnx_path,
                       const std::vector<std::string>& outputs, int threads)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.file = onnx_path.string();
  InitializeXnnpack(m.file);
  onnx::ModelProto model;
  {
    std::ifstream in(onnx_path, std::ios::binary);
    if (!in) throw std::runtime_error(m.file + ": cannot open");
    if (!model.ParseFromIstream(&in)) throw std::runtime_error(m.file + ": not an ONNX model");
  }
  const onnx::GraphProto& g = model.graph();
  auto fail = [&](const onnx::NodeProto& n, const std::string& why) {
    return std::runtime_error(
        fmt::format("{}: node '{}' ({}): {}", m.file, n.name(), n.op_type(), why));
  };
  std::map<std::string, Constant> constants;
  for (const auto& t : g.initializer()) {
    try {
      constants[t.name()] = ReadConstant(t);
    } catch (const std::exception& e) {
      throw std::runtime_error(m.file + ": " + e.what());
    }
  }
  // The nodes the requested outputs need, and each value's live consumers.
  std::map<std::string, int> producer;
  for (int k = 0; k < g.node_size(); ++k) {
    for (const auto& o : g.node(k).output()) producer[o] = k;
  }
  std::vector<bool> live(g.node_size(), false);
  std::vector<std::string> stack(outputs.begin(), outputs.end());
  for (const std::string& o : outputs) {
    if (!producer.count(o)) throw std::runtime_error(m.file + ": no output '" + o + "'");
  }
  while (!stack.empty()) {
    const std::string name = stack.back();
    stack.pop_back();
    const auto it = producer.find(name);
    if (it == producer.end() || live[it->second]) continue;
    live[it->second] = true;
    for (const auto& i : g.node(it->second).input()) stack.push_back(i);
  }
  std::map<std::string, std::vector<int>> consumers;
  for (int k = 0; k < g.node_size(); ++k) {
    if (!live[k]) continue;
    for (const auto& i : g.node(k).input()) consumers[i].push_back(k);
  }
  // The graph input (the one input that is not a constant), NCHW batch 1.
  std::map<std::string, Value> values;
  const onnx::ValueInfoProto* input = nullptr;
  for (const auto& i : g.input()) {
    if (!constants.count(i.name())) {
      if (input) throw std::runtime_error(m.file + ": more than one graph input");
      input = &i;
    }
  }
  if (!input) throw std::runtime_error(m.file + ": no graph input");
  Value in_value;
  for (const auto& d : input->type().tensor_type().shape().dim())
    in_value.dims.push_back(d.dim_value());
  if (in_value.dims.size() != 4 || in_value.dims[0] != 1 || in_value.dims[1] <= 0 ||
      in_value.dims[2] <= 0 || in_value.dims[3] <= 0)
    throw std::runtime_error(m.file + ": the input must be [1, C, H, W] with known sizes");
  in_value.nhwc = true;
  m.channels = static_cast<int>(in_value.dims[1]);
  m.height = static_cast<int>(in_value.dims[2]);
  m.width = static_cast<int>(in_value.dims[3]);
  const std::uint32_t num_external = 1 + static_cast<std::uint32_t>(outputs.size());
  m.Check(xnn_create_subgraph(num_external, 0, &m.subgraph), nullptr, "the subgraph");
  in_value.id = m.Define(in_value, nullptr, 0, XNN_VALUE_FLAG_EXTERNAL_INPUT, nullptr);
  values[input->name()] = in_value;
  // A value an op writes: an external output when requested.
  auto define_output = [&](const std::string& name, Value v, const onnx::NodeProto& n) {
    const auto it = std::find(outputs.begin(), outputs.end(), name);
    if (it != outputs.end()) {
      const std::uint32_t ext = 1 + static_cast<std::uint32_t>(it - outputs.begin());
      v.id = m.Define(v, nullptr, ext, XNN_VALUE_FLAG_EXTERNAL_OUTPUT, &n);
    } else {
      v.id = m.Define(v, nullptr, XNN_INVALID_VALUE_ID, 0, &n);
    }
    values[name] = v;
  };
  auto value_of = [&](const onnx::NodeProto& n, int k) -> const Value& {
    if (k >= n.input_size()) throw fail(n, fmt::format("input {} missing", k));
    const auto it = values.find(n.input(k));
    if (it == values.end()) throw fail(n, "input '" + n.input(k) + "' is not computed");
    return it->second;
  };
  auto constant_of = [&](const onnx::NodeProto& n, int k) -> const Constant* {
    if (k >= n.input_size() || n.input(k).empty()) return nullptr;
    const auto it = constants.find(n.input(k));
    if (it == constants.end()) throw fail(n, "input '" + n.input(k) + "' must be a constant");
    return &it->second;
  };
  // Clip bounds of a node (attributes before opset 11, inputs after).
  auto clip_bounds = [&](const onnx::NodeProto& n) {
    const Attributes a(n);
    float lo = a.Float("min").value_or(-kInf), hi = a.Float("max").value_or(kInf);
    if (const Constant* c = constant_of(n, 1); c && !c->f.empty()) lo = c->f[0];
    if (const Constant* c = constant_of(n, 2); c && !c->f.empty()) hi = c->f[0];
    return std::pair<float, float>(lo, hi);
  };
  // Spatial zero pads that feed only convolutions are folded into them.
  struct PendingPad {
    std::string source;
    std::int64_t top, left, bottom, right;
  };
  std::map<std::string, PendingPad> pending_pads;
  std::set<int> fused;  // Clip nodes folded into their convolution
  for (int k = 0; k < g.node_size(); ++k) {
    if (!live[k] || fused.count(k)) continue;
    const onnx::NodeProto& n = g.node(k);
    const Attributes a(n);
    const std::string& op = n.op_type();
    if (n.output_size() < 1) throw fail(n, "no output");
    const std::string& out = n.output(0);
    if (op == "Conv") {
      std::string x_name = n.input(0);
      std::int64_t pt = 0, pl = 0, pb = 0, pr = 0;
      if (const auto it = pending_pads.find(x_name); it != pending_pads.end()) {
        x_name = it->second.source;
        pt = it->second.top;
        pl = it->second.left;
        pb = it->second.bottom;
        pr = it->second.right;
      }
      const auto xit = values.find(x_name);
      if (xit == values.end()) throw fail(n, "input '" + x_name + "' is not computed");
      const Value& x = xit->second;
      const Constant* w = constant_of(n, 1);
      const Constant* b = constant_of(n, 2);
      if (!x.nhwc || !w || w->f.empty() || w->dims.size() != 4)
        throw fail(n, "needs an NCHW input and a 4-D float weight");
      if (a.String("auto_pad", "NOTSET") != "NOTSET") throw fail(n, "auto_pad is not supported");
      const std::int64_t O = w->dims[0], I = x.dims[1], kh = w->dims[2], kw = w->dims[3];
      const std::int64_t group = a.Int("group", 1);
      const auto strides = a.Ints("strides", {1, 1}), dil = a.Ints("dilations", {1, 1});
      const auto pads = a.Ints("pads", {0, 0, 0, 0});
      if (strides.size() != 2 || dil.size() != 2 || pads.size() != 4) throw fail(n, "2-D only");
      pt += pads[0];
      pl += pads[1];
      pb += pads[2];
      pr += pads[3];
      const bool depthwise = group > 1 && group == I && w->dims[1] == 1 && O % I == 0;
      if (group != 1 && !depthwise) throw fail(n, "grouped convolution that is not depthwise");
      if (group == 1 && w->dims[1] != I) throw fail(n, "weight channels do not match the input");
      // Output range: a Clip that alone reads this output is folded in.
      float lo = -kInf, hi = kInf;
      std::string y_name = out;
      if (const auto c = consumers.find(out); c != consumers.end() && c->second.size() == 1 &&
                                              g.node(c->second[0]).op_type() == "Clip") {
        std::tie(lo, hi) = clip_bounds(g.node(c->second[0]));
        y_name = g.node(c->second[0]).output(0);
        fused.insert(c->second[0]);
      }
      // Weights in XNNPACK's layouts: OHWI, depthwise 1HWC (C = I x multiplier).
      std::vector<float> filter(static_cast<size_t>(O) * kh * kw * (depthwise ? 1 : I));
      for (std::int64_t o = 0; o < O; ++o)
        for (std::int64_t y = 0; y < kh; ++y)
          for (std::int64_t xx = 0; xx < kw; ++xx) {
            if (depthwise) {
              filter[(y * kw + xx) * O + o] = w->f[((o * 1 + 0) * kh + y) * kw + xx];
            } else {
              for (std::int64_t i = 0; i < I; ++i)
                filter[((o * kh + y) * kw + xx) * I + i] = w->f[((o * I + i) * kh + y) * kw + xx];
            }
          }
      std::vector<float> bias(O, 0.0f);
      if (b) {
        if (static_cast<std::int64_t>(b->f.size()) != O) throw fail(n, "bias of the wrong size");
        bias = b->f;
      }
      // XNNPACK may read (never write) XNN_EXTRA_BYTES past a tensor's end.
      filter.resize(filter.size() + kExtraFloats, 0.0f);
      bias.resize(bias.size() + kExtraFloats, 0.0f);
      m.static_data.push_back(std::move(filter));
      const float* filter_data = m.static_data.back().data();
      m.static_data.push_back(std::move(bias));
      const float* bias_data = m.static_data.back().data();
      Value wv, bv;
      wv.dims = depthwise ? std::vector<std::int64_t>{1, kh, kw, O}
                          : std::vector<std::int64_t>{O, kh, kw, I};
      bv.dims = {O};
      const std::uint32_t filter_id = m.Define(wv, filter_data, XNN_INVALID_VALUE_ID, 0, &n);
      const std::uint32_t bias_id = m.Define(bv, bias_data, XNN_INVALID_VALUE_ID, 0, &n);
      Value y;
      y.nhwc = true;
      const std::int64_t H = x.dims[2], W = x.dims[3];
      const std::int64_t Ho = (H + pt + pb - dil[0] * (kh - 1) - 1) / strides[0] + 1;
      const std::int64_t Wo = (W + pl + pr - dil[1] * (kw - 1) - 1) / strides[1] + 1;
      if (Ho <= 0 || Wo <= 0) throw fail(n, "empty output");
      y.dims = {1, O, Ho, Wo};
      define_output(y_name, y, n);
      const std::uint32_t y_id = values[y_name].id;
      if (depthwise) {
        m.Check(xnn_define_depthwise_convolution_2d(m.subgraph, pt, pr, pb, pl, kh, kw, strides[0],
                                                    strides[1], dil[0], dil[1], O / I, I, lo, hi,
                                                    x.id, filter_id, bias_id, y_id, 0),
                &n, "the depthwise convolution");
      } else {
        m.Check(xnn_define_convolution_2d(m.subgraph, pt, pr, pb, pl, kh, kw, strides[0],
                                          strides[1], dil[0], dil[1], 1, I, O, lo, hi, x.id,
                                          filter_id, bias_id, y_id, 0),
                &n, "the convolution");
      }
    } else if (op == "Clip") {
      const Value& x = value_of(n, 0);
      const auto [lo, hi] = clip_bounds(n);
      Value y = x;
      define_output(out, y, n);
      m.Check(xnn_define_clamp(m.subgraph, lo, hi, x.id, values[out].id, 0), &n, "the clamp");
    } else if (op == "Add") {
      const Value& x0 = value_of(n, 0);
      const Value& x1 = value_of(n, 1);
      if (x0.dims != x1.dims || x0.nhwc != x1.nhwc) throw fail(n, "inputs of different shapes");
      define_output(out, x0, n);
      m.Check(xnn_define_add2(m.subgraph, -kInf, kInf, x0.id, x1.id, values[out].id, 0), &n,
              "the addition");
    } else if (op == "Pad") {
      const Value& x = value_of(n, 0);
      if (a.String("mode", "constant") != "constant") throw fail(n, "only constant padding");
      std::vector<std::int64_t> pads = a.Ints("pads", {});
      if (const Constant* p = constant_of(n, 1)) pads = p->i;
      float value = a.Float("value").value_or(0.0f);
      if (const Constant* v = constant_of(n, 2); v && !v->f.empty()) value = v->f[0];
      if (!x.nhwc || pads.size() != 8) throw fail(n, "needs an NCHW input and 8 pads");
      for (std::int64_t p : pads) {
        if (p < 0) throw fail(n, "negative pads (cropping) are not supported");
      }
      const auto c = consumers.find(out);
      const bool spatial = pads[0] == 0 && pads[1] == 0 && pads[4] == 0 && pads[5] == 0;
      bool only_convs = c != consumers.end() && !c->second.empty() &&
                        std::find(outputs.begin(), outputs.end(), out) == outputs.end();
      if (only_convs) {
        for (int q : c->second)
          only_convs &= g.node(q).op_type() == "Conv" && g.node(q).input(0) == out;
      }
      if (spatial && value == 0.0f && only_convs) {
        pending_pads[out] = {n.input(0), pads[2], pads[3], pads[6], pads[7]};
        continue;
      }
      Value y;
      y.nhwc = true;
      y.dims = {x.dims[0] + pads[0] + pads[4], x.dims[1] + pads[1] + pads[5],
                x.dims[2] + pads[2] + pads[6], x.dims[3] + pads[3] + pads[7]};
      define_output(out, y, n);
      // NCHW pads to NHWC order.
      const size_t pre[4] = {size_t(pads[0]), size_t(pads[2]), size_t(pads[3]), size_t(pads[1])};
      const size_t post[4] = {size_t(pads[4]), size_t(pads[6]), size_t(pads[7]), size_t(pads[5])};
      m.Check(xnn_define_static_constant_pad(m.subgraph, pre, post, value, x.id, values[out].id, 0),
              &n, "the padding");
    } else if (op == "MaxPool") {
      const Value& x = value_of(n, 0);
      const auto kernel = a.Ints("kernel_shape", {}), strides = a.Ints("strides", {1, 1});
      const auto pads = a.Ints("pads", {0, 0, 0, 0}), dil = a.Ints("dilations", {1, 1});
      if (!x.nhwc || kernel.size() != 2 || strides.size() != 2 || pads.size() != 4 ||
          a.Int("ceil_mode", 0) != 0 || a.String("auto_pad", "NOTSET") != "NOTSET")
        throw fail(n, "2-D pooling with explicit pads and floor rounding only");
      Value y;
      y.nhwc = true;
      y.dims = {1, x.dims[1],
                (x.dims[2] + pads[0] + pads[2] - dil[0] * (kernel[0] - 1) - 1) / strides[0] + 1,
                (x.dims[3] + pads[1] + pads[3] - dil[1] * (kernel[1] - 1) - 1) / strides[1] + 1};
      define_output(out, y, n);
      m.Check(xnn_define_max_pooling_2d(m.subgraph, pads[0], pads[3], pads[2], pads[1], kernel[0],
                                        kernel[1], strides[0], strides[1], dil[0], dil[1], -kInf,
                                        kInf, x.id, values[out].id, 0),
              &n, "the max pooling");
    } else if (op == "Sigmoid") {
      const Value& x = value_of(n, 0);
      define_output(out, x, n);
      m.Check(xnn_define_sigmoid(m.subgraph, x.id, values[out].id, 0), &n, "the sigmoid");
    } else if (op == "Transpose") {
      const Value& x = value_of(n, 0);
      if (!x.nhwc || a.Ints("perm", {}) != std::vector<std::int64_t>{0, 2, 3, 1})
        throw fail(n, "only NCHW -> NHWC (perm 0, 2, 3, 1) of a 4-D tensor");
      if (std::find(outputs.begin(), outputs.end(), out) != outputs.end())
        throw fail(n, "a transpose cannot be a requested output");
      // Stored NHWC already: the same data, now in the ONNX row-major layout.
      Value y;
      y.dims = {x.dims[0], x.dims[2], x.dims[3], x.dims[1]};
      y.nhwc = false;
      y.id = x.id;
      values[out] = y;
    } else if (op == "Reshape") {
      const Value& x = value_of(n, 0);
      const Constant* s = constant_of(n, 1);
      if (!s || s->i.empty()) throw fail(n, "needs a constant shape");
      if (x.nhwc && !(x.dims[2] == 1 && x.dims[3] == 1))
        throw fail(n, "reshaping an NCHW tensor stored NHWC (transpose it first)");
      std::int64_t total = 1, known = 1, unknown = -1;
      for (std::int64_t d : x.dims) total *= d;
      std::vector<std::int64_t> dims = s->i;
      for (size_t i = 0; i < dims.size(); ++i) {
        if (dims[i] == 0 && i < x.dims.size()) dims[i] = x.dims[i];
        if (dims[i] == -1) {
          unknown = static_cast<std::int64_t>(i);
        } else {
          known *= dims[i];
        }
      }
      if (unknown >= 0) dims[unknown] = known > 0 ? total / known : 0;
      std::int64_t check = 1;
      for (std::int64_t d : dims) check *= d;
      if (check != total) throw fail(n, "the shape does not hold the input's elements");
      Value y;
      y.dims = dims;
      define_output(out, y, n);
      const std::vector<size_t> shape(dims.begin(), dims.end());
      m.Check(xnn_define_static_reshape(m.subgraph, shape.size(), shape.data(), x.id,
                                        values[out].id, 0),
              &n, "the reshape");
    } else {
      throw fail(n, "op not supported by the XNNPACK runner");
    }
  }
  m.outputs.resize(outputs.size());
  for (size_t o = 0; o < outputs.size(); ++o) {
    const auto it = values.find(outputs[o]);
    if (it == values.end())
      throw std::runtime_error(m.file + ": output '" + outputs[o] + "' not built");
    size_t count = 1;
    for (std::int64_t d : it->second.dims) count *= static_cast<size_t>(d);
    m.output_sizes.push_back(count);
    m.outputs[o].assign(count + kExtraFloats, 0.0f);
  }
  if (threads > 1) m.pool = pthreadpool_create(static_cast<size_t>(threads));
  m.Check(xnn_create_runtime_v2(m.subgraph, m.pool, 0, &m.runtime), nullptr, "the runtime");
  // The external buffers never move: bound once.
  m.input.assign(static_cast<size_t>(m.height) * m.width * m.channels + kExtraFloats, 0.0f);
  std::vector<xnn_external_value> ext;
  ext.push_back({0, m.input.data()});
  for (size_t o = 0; o < m.outputs.size(); ++o)
    ext.push_back({1 + static_cast<std::uint32_t>(o), m.outputs[o].data()});
  m.Check(xnn_setup_runtime(m.runtime, ext.size(), ext.data()), nullptr, "the run's set-up");
}

XnnpackNet::~XnnpackNet() = default;

int XnnpackNet::input_height() const { return impl_->height; }
int XnnpackNet::input_width() const { return impl_->width; }
int XnnpackNet::input_channels() const { return impl_->channels; }

float* XnnpackNet::input() { return impl_->input.data(); }

std::vector<std::vector<float>> XnnpackNet::Run() {
  Impl& m = *impl_;
  m.Check(xnn_invoke_runtime(m.runtime), nullptr, "the run");
  std::vector<std::vector<float>> result(m.outputs.size());
  for (size_t o = 0; o < m.outputs.size(); ++o)
    result[o].assign(m.outputs[o].begin(), m.outputs[o].begin() + m.output_sizes[o]);
  return result;
}

std::vector<std::vector<float>> XnnpackNet::Run(const float* input_nhwc) {
  const size_t n = static_cast<size_t>(impl_->height) * impl_->width * impl_->channels;
  std::copy(input_nhwc, input_nhwc + n, impl_->input.begin());
  return Run();
}

}  // namespace stagecap
