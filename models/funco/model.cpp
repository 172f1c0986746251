#include "models/funco/model.hpp"

#include <cmath>
#include <stdexcept>

#include "models/hand/targets.hpp"

namespace funco::model {

using namespace nn;

// ---------------------------------------------------------------- hand inputs

HandInput make_hand_input(const HandTensors& t, const FuncoConfig& cfg) {
  const int64_t S = kSlots, P = t.cloud_points, K = t.references, Q = std::min<int64_t>(cfg.surface_points, P);
  if (P < 1 || K < 1 || int64_t(t.valid.size()) != S) throw std::invalid_argument("make_hand_input: hand '" + t.hand + "' has no clouds or references");
  HandInput h;
  h.hand = t.hand;
  h.right_handed = t.right_handed;
  h.references = int(K);
  h.cloud = Tensor({S, P, 4});
  h.valid = Tensor({S});
  h.attributes = Tensor({S, kNodeAttr});
  h.surface = Tensor({S, Q, 3});
  h.surface_w = Tensor({S, Q});
  h.region = Tensor({S, Q, 3});
  h.region_w = Tensor({S, Q});
  for (int64_t s = 0; s < S; ++s) {
    if (!t.valid[size_t(s)]) continue;
    h.valid.data()[s] = 1;
    for (int a = 0; a < kNodeAttr; ++a) h.attributes.data()[s * kNodeAttr + a] = t.node_attr(s, a);
    const float* c = &t.clouds[size_t(s) * P * 3];
    const float* w = &t.region[size_t(s) * P];
    for (int64_t j = 0; j < P; ++j) {
      float* o = h.cloud.data() + (s * P + j) * 4;
      for (int a = 0; a < 3; ++a) o[a] = c[j * 3 + a] / cfg.length_unit;
      o[3] = w[j] > 0 ? 1.f : 0.f;
    }
    for (int64_t q = 0; q < Q; ++q) {  // even stride over the (area-weighted) samples
      int64_t j = q * P / Q;
      for (int a = 0; a < 3; ++a) h.surface.data()[(s * Q + q) * 3 + a] = c[j * 3 + a];
      h.surface_w.data()[s * Q + q] = 1.f / float(Q);
    }
    std::vector<int64_t> reg;
    for (int64_t j = 0; j < P; ++j)
      if (w[j] > 0) reg.push_back(j);
    if (reg.empty()) continue;  // no interaction region: never a contact part
    double tot = 0;
    for (int64_t q = 0; q < Q; ++q) tot += w[reg[size_t(q * int64_t(reg.size()) / Q)]];
    for (int64_t q = 0; q < Q; ++q) {
      int64_t j = reg[size_t(q * int64_t(reg.size()) / Q)];
      for (int a = 0; a < 3; ++a) h.region.data()[(s * Q + q) * 3 + a] = c[j * 3 + a];
      h.region_w.data()[s * Q + q] = float(w[j] / tot);
    }
  }
  h.adjacency = Tensor({S, S});
  for (size_t e = 0; e + 1 < t.edges.size(); e += 2) {
    int a = t.edges[e], b = t.edges[e + 1];
    h.adjacency.data()[a * S + b] = h.adjacency.data()[b * S + a] = 1;
  }
  for (int64_t a = 0; a < S; ++a) {
    float deg = 0;
    for (int64_t b = 0; b < S; ++b) deg += h.adjacency.data()[a * S + b];
    if (deg > 0)
      for (int64_t b = 0; b < S; ++b) h.adjacency.data()[a * S + b] /= deg;
  }
  const int64_t NB = cfg.max_hops + 2;
  h.hops = Tensor({S, S, NB});
  for (int64_t a = 0; a < S; ++a)
    for (int64_t b = 0; b < S; ++b) {
      int hop = t.hops(a, b);
      int64_t bucket = (hop < 0 || !t.valid[size_t(a)] || !t.valid[size_t(b)]) ? NB - 1 : std::min<int64_t>(hop, cfg.max_hops);
      h.hops.data()[(a * S + b) * NB + bucket] = 1;
    }
  h.ref = Tensor::from({K, S, 6}, t.ref_poses);
  return h;
}

// ---------------------------------------------------------------- geometry

PartPoses compose_poses(const Var& x, const Tensor& ref, const Tensor& scale) {
  const int64_t B = x.size(0), S = x.size(1);
  if (x.shape() != Shape{B, S, 6} || ref.shape() != Shape{B, S, 6} || scale.shape() != Shape{B})
    throw std::invalid_argument("compose_poses: x " + shape_str(x.shape()) + ", ref " + shape_str(ref.shape()) +
                                ", scale " + shape_str(scale.shape()) + " do not agree");
  Tensor notwrist = Tensor::ones({1, S, 1});
  notwrist.data()[0] = 0;
  Var xr = x * Var(notwrist);  // the wrist slot's rel pose is the identity (its x is the wrist pose itself)
  Tensor refc = ref.contiguous();
  Var ref_t(refc.slice(2, 0, 3).contiguous()), ref_w(refc.slice(2, 3, 6).contiguous());
  Tensor ref_R = axis_angle_to_matrix(ref_w).value();
  PartPoses p;
  p.trel = ref_t + slice(xr, 2, 0, 3) * Var(scale.reshape({B, 1, 1}));
  p.Rrel = matmul(Var(ref_R), axis_angle_to_matrix(slice(xr, 2, 3, 6)));
  Var x0 = reshape(slice(x, 1, 0, 1), {B, 6});
  p.tw = slice(x0, 1, 0, 3) * Var(scale.reshape({B, 1}));
  p.Rw = axis_angle_to_matrix(slice(x0, 1, 3, 6));
  return p;
}

static Tensor flip_vector(const Tensor& mirror, const Shape& shape) {  // (1, 1, mirror_b) broadcast to shape
  Tensor f = Tensor::ones(shape);
  const int64_t B = mirror.size(0);
  for (int64_t b = 0; b < B; ++b) f.data()[b * 3 + 2] = mirror.data()[b];
  return f;
}

Var parts_to_object(const PartPoses& p, const Var& local, const Tensor& mirror) {
  const int64_t B = local.size(0), S = local.size(1), Q = local.size(2);
  Var pm = transform_points(p.Rrel, p.trel, local) * Var(flip_vector(mirror, {B, 1, 1, 3}));
  return transform_points(p.Rw, p.tw, reshape(pm, {B, S * Q, 3}));
}

// Node–node geometry from part poses: relative translation (in i's frame, / length), distance, R_iᵀR_j.
static Var nn_geometry(const PartPoses& p, float length) {
  Var d = unsqueeze(p.trel, 1) - unsqueeze(p.trel, 2);  // [B, i, j, 3] = t_j − t_i
  Var tij = matmul(d, p.Rrel) * (1.f / length);
  Var dist = sqrt(sum(square(tij), {-1}, true) + 1e-8f);
  Var Rij = matmul(transpose(unsqueeze(p.Rrel, 2), -1, -2), unsqueeze(p.Rrel, 1));
  const int64_t B = tij.size(0), S = tij.size(1);
  return concat({tij, dist, reshape(Rij, {B, S, S, 9})}, -1);
}

// Object–node geometry: patch centres in each part's canonical frame (/ object scale), their distance and the
// part's orientation in the object frame.
static Var on_geometry(const PartPoses& p, const Conditioning& c) {
  const int64_t B = c.rows(), S = c.valid.size(1), M = c.centres.size(1);
  Var cw = matmul(Var(c.centres) - unsqueeze(p.tw, 1), p.Rw) * Var(flip_vector(c.mirror, {B, 1, 3}));  // mirrored wrist frame
  Tensor inv = Tensor::empty({B, 1, 1, 1});
  for (int64_t b = 0; b < B; ++b) inv.data()[b] = 1.f / c.scale.data()[b];
  Var cp = matmul(unsqueeze(cw, 1) - unsqueeze(p.trel, 2), p.Rrel) * Var(inv);
  Var dist = sqrt(sum(square(cp), {-1}, true) + 1e-8f);
  Tensor rowflip = Tensor::ones({B, 1, 3, 1});
  for (int64_t b = 0; b < B; ++b) rowflip.data()[b * 3 + 2] = c.mirror.data()[b];
  Var Rop = matmul(unsqueeze(p.Rw, 1), p.Rrel * Var(rowflip));  // [B, S, 3, 3]
  Var Rb = broadcast_to(reshape(Rop, {B, S, 1, 9}), {B, S, M, 9});
  return concat({cp, dist, Rb}, -1);
}

// ---------------------------------------------------------------- denoiser unit

struct Unit : Module {
  Unit(const FuncoConfig& c, Rng& r)
      : D(c.node_dim), Dr(c.rel_dim), H(c.heads), time(D, D, r),
        on_norm(D), on_q(D, D, r), on_k(D, D, r), on_v(D, D, r), on_o(D, D, r),
        on_geom(kOnGeom, Dr, r), on_node(D, Dr, r, false), on_out(Dr, Dr, r), on_bias(Dr, H, r), on_val(H * Dr, D, r),
        ffn_on_norm(D), ffn_on({D, c.ffn_mult * D, D}, r, Activation::GELU),
        nn_norm(D), nn_q(D, D, r), nn_k(D, D, r), nn_v(D, D, r), nn_o(D, D, r),
        nn_geom(kNnGeom, Dr, r), nn_edge(Dr, Dr, r, false), nn_i(D, Dr, r, false), nn_j(D, Dr, r, false),
        nn_out(Dr, Dr, r), nn_bias(Dr, H, r), nn_val(H * Dr, D, r),
        ffn_norm(D), ffn({D, c.ffn_mult * D, D}, r, Activation::GELU) {
    register_module("time", time);
    register_module("on_norm", on_norm), register_module("on_q", on_q), register_module("on_k", on_k);
    register_module("on_v", on_v), register_module("on_o", on_o), register_module("on_geom", on_geom);
    register_module("on_node", on_node), register_module("on_out", on_out), register_module("on_bias", on_bias);
    register_module("on_val", on_val);
    register_module("ffn_on_norm", ffn_on_norm), register_module("ffn_on", ffn_on);
    register_module("nn_norm", nn_norm), register_module("nn_q", nn_q), register_module("nn_k", nn_k);
    register_module("nn_v", nn_v), register_module("nn_o", nn_o), register_module("nn_geom", nn_geom);
    register_module("nn_edge", nn_edge), register_module("nn_i", nn_i), register_module("nn_j", nn_j);
    register_module("nn_out", nn_out), register_module("nn_bias", nn_bias), register_module("nn_val", nn_val);
    register_module("ffn_norm", ffn_norm), register_module("ffn", ffn);
  }

  Var heads(const Linear& proj, const Var& x) const {  // [B, L, D] -> [B, H, L, D/H]
    return permute(reshape(proj(x), {x.size(0), x.size(1), H, D / H}), {0, 2, 1, 3});
  }

  Conditioning::Unit precompute(const Conditioning& c) const { return {heads(on_k, c.objects), heads(on_v, c.objects), nn_edge(c.edges)}; }

  // Relation-aware attention: logits q·k/√d + bias(rel); values v + rel (aggregated by the same weights).
  // K, V: [B, H, L, D/H].
  Var attend(const Var& a, const Var& K, const Var& V, const Var& rel, const Linear& q, const Linear& o, const Linear& bias,
             const Linear& val, const Tensor& key_mask) const {
    const int64_t B = a.size(0), S = a.size(1), dh = D / H;
    Var Q = heads(q, a);
    Var logits = matmul(Q, transpose(K, -1, -2)) * (1.f / std::sqrt(float(dh))) + permute(bias(rel), {0, 3, 1, 2});
    Var att = softmax(logits, -1, key_mask);                                       // [B, H, S, L]
    Var out = reshape(permute(matmul(att, V), {0, 2, 1, 3}), {B, S, D});
    Var ra = reshape(matmul(permute(att, {0, 2, 1, 3}), rel), {B, S, H * Dr});  // [B, S, H, Dr]
    return o(out) + val(ra);
  }

  Var operator()(Var h, const Var& temb, const Var& g_on, const Var& g_nn, const Conditioning::Unit& pre,
                 const Tensor& key_mask, const Var& valid3) const {
    h = h + time(temb);
    Var a = on_norm(h);
    Var r_on = on_out(gelu(on_geom(g_on) + unsqueeze(on_node(a), 2)));  // [B, S, M, Dr]
    h = h + attend(a, pre.on_k, pre.on_v, r_on, on_q, on_o, on_bias, on_val, Tensor());
    h = h + ffn_on(ffn_on_norm(h));
    a = nn_norm(h);
    Var r_nn = nn_out(gelu(nn_geom(g_nn) + pre.edge + unsqueeze(nn_i(a), 2) + unsqueeze(nn_j(a), 1)));
    h = h + attend(a, heads(nn_k, a), heads(nn_v, a), r_nn, nn_q, nn_o, nn_bias, nn_val, key_mask);
    h = h + ffn(ffn_norm(h));
    return h * valid3;
  }

  int64_t D, Dr, H;
  Linear time;
  LayerNorm on_norm;
  Linear on_q, on_k, on_v, on_o, on_geom, on_node, on_out, on_bias, on_val;
  LayerNorm ffn_on_norm;
  MLP ffn_on;
  LayerNorm nn_norm;
  Linear nn_q, nn_k, nn_v, nn_o, nn_geom, nn_edge, nn_i, nn_j, nn_out, nn_bias, nn_val;
  LayerNorm ffn_norm;
  MLP ffn;
};

// ---------------------------------------------------------------- model

FuncoModel::FuncoModel(const FuncoConfig& cfg) : cfg_(cfg), init_rng_(cfg.seed * 0x9E3779B97F4A7C15ull + 17) {
  cfg_.validate();
  Rng& r = init_rng_;
  const int64_t D = cfg_.node_dim, Dr = cfg_.rel_dim;
  int64_t in = 4;
  for (size_t i = 0; i < cfg_.pointnet.size(); ++i) {
    pointnet_.push_back(std::make_unique<Linear>(in, cfg_.pointnet[i], r));
    register_module("pointnet." + std::to_string(i), *pointnet_.back());
    in = cfg_.pointnet[i];
  }
  node_fuse_ = std::make_unique<MLP>(std::vector<int64_t>{in + kNodeAttr, D, D}, r, Activation::GELU);
  register_module("node_fuse", *node_fuse_);
  for (int64_t l = 0; l < cfg_.mp_layers; ++l) {
    message_.push_back(std::make_unique<MLP>(std::vector<int64_t>{2 * D, D, D}, r, Activation::GELU));
    message_norm_.push_back(std::make_unique<LayerNorm>(D));
    register_module("message." + std::to_string(l), *message_.back());
    register_module("message_norm." + std::to_string(l), *message_norm_.back());
  }
  edge_mlp_ = std::make_unique<MLP>(std::vector<int64_t>{kNnGeom + cfg_.max_hops + 2, Dr, Dr}, r, Activation::GELU);
  register_module("edge", *edge_mlp_);
  object_mlp_ = std::make_unique<MLP>(std::vector<int64_t>{cfg_.object_dim, D, D}, r, Activation::GELU);
  register_module("object", *object_mlp_);
  time_mlp_ = std::make_unique<MLP>(std::vector<int64_t>{D, D, D}, r, Activation::SiLU);
  register_module("time", *time_mlp_);
  x_embed = std::make_unique<Linear>(6, D, r);
  register_module("x_embed", *x_embed);
  for (int64_t u = 0; u < cfg_.units; ++u) {
    units_.push_back(std::make_unique<Unit>(cfg_, r));
    register_module("unit." + std::to_string(u), *units_.back());
  }
  out_norm_ = std::make_unique<LayerNorm>(D);
  register_module("out_norm", *out_norm_);
  head = std::make_unique<Linear>(D, 6, r);
  register_module("head", *head);
}

FuncoModel::~FuncoModel() = default;

Var FuncoModel::encode_nodes(const std::vector<const HandInput*>& hands) const {
  const int64_t Hn = int64_t(hands.size()), S = kSlots;
  if (Hn == 0) throw std::invalid_argument("encode_nodes: no hands");
  const int64_t P = hands[0]->cloud.size(1);
  Tensor cloud({Hn, S, P, 4}), mask({Hn, S, 1, 1}), attr({Hn, S, kNodeAttr}), adj({Hn, S, S}), valid({Hn, S, 1});
  for (int64_t h = 0; h < Hn; ++h) {
    const HandInput& hi = *hands[size_t(h)];
    if (hi.cloud.size(1) != P) throw std::invalid_argument("encode_nodes: hands with different cloud sizes");
    std::copy_n(hi.cloud.data(), S * P * 4, cloud.data() + h * S * P * 4);
    std::copy_n(hi.valid.data(), S, mask.data() + h * S);
    std::copy_n(hi.valid.data(), S, valid.data() + h * S);
    std::copy_n(hi.attributes.data(), S * kNodeAttr, attr.data() + h * S * kNodeAttr);
    std::copy_n(hi.adjacency.data(), S * S, adj.data() + h * S * S);
  }
  Var f(cloud);
  for (auto& l : pointnet_) f = relu((*l)(f));
  Var pooled = max_pool(f, 2, mask);  // [H, S, C]; absent slots → 0
  Var h = (*node_fuse_)(concat({pooled, Var(attr)}, -1)) * Var(valid);
  for (size_t l = 0; l < message_.size(); ++l) {
    Var agg = matmul(Var(adj), h);  // mean over graph neighbours
    h = (*message_norm_[l])(h + (*message_[l])(concat({h, agg}, -1))) * Var(valid);
  }
  return h;
}

Var FuncoModel::encode_edges(const Tensor& ref, const Tensor& hops) const {
  const int64_t B = ref.size(0);
  PartPoses p = compose_poses(Var(Tensor({B, kSlots, 6})), ref, Tensor::ones({B}));
  return (*edge_mlp_)(concat({nn_geometry(p, cfg_.length_unit), Var(hops)}, -1));
}

Var FuncoModel::encode_objects(const Tensor& objects) const { return (*object_mlp_)(Var(objects)); }

Conditioning FuncoModel::condition(const std::vector<const HandInput*>& hands, const std::vector<RowSpec>& rows) const {
  const int64_t B = int64_t(rows.size()), S = kSlots, NB = cfg_.max_hops + 2;
  if (B == 0) throw std::invalid_argument("condition: no rows");
  const int64_t M = rows[0].object.size(0);
  Conditioning c;
  c.ref = Tensor({B, S, 6});
  c.valid = Tensor({B, S});
  c.scale = Tensor({B});
  c.mirror = Tensor({B});
  c.centres = Tensor({B, M, 3});
  Tensor hops({B, S, S, NB}), obj({B, M, cfg_.object_dim});
  std::vector<int64_t> hand_of;
  for (int64_t b = 0; b < B; ++b) {
    const RowSpec& r = rows[size_t(b)];
    if (r.hand < 0 || r.hand >= int(hands.size())) throw std::invalid_argument("condition: row hand index out of range");
    const HandInput& h = *hands[size_t(r.hand)];
    if (r.reference < 0 || r.reference >= h.references) throw std::invalid_argument("condition: reference index out of range");
    if (r.object.shape() != Shape{M, cfg_.object_dim} || r.centres.shape() != Shape{M, 3} || !(r.scale > 0))
      throw std::invalid_argument("condition: object conditioning " + shape_str(r.object.shape()) + " / centres " +
                                  shape_str(r.centres.shape()) + " do not match [" + std::to_string(M) + ", " +
                                  std::to_string(cfg_.object_dim) + "]");
    hand_of.push_back(r.hand);
    std::copy_n(h.ref.data() + int64_t(r.reference) * S * 6, S * 6, c.ref.data() + b * S * 6);
    std::copy_n(h.valid.data(), S, c.valid.data() + b * S);
    std::copy_n(h.hops.data(), S * S * NB, hops.data() + b * S * S * NB);
    Tensor o = r.object.contiguous(), ce = r.centres.contiguous();
    std::copy_n(o.data(), M * cfg_.object_dim, obj.data() + b * M * cfg_.object_dim);
    std::copy_n(ce.data(), M * 3, c.centres.data() + b * M * 3);
    c.scale.data()[b] = r.scale;
    c.mirror.data()[b] = h.right_handed ? -1.f : 1.f;
  }
  c.nodes = index_select(encode_nodes(hands), 0, Index({B}, hand_of));
  c.edges = encode_edges(c.ref, hops);
  c.objects = encode_objects(obj);
  for (auto& u : units_) c.units.push_back(u->precompute(c));
  return c;
}

Var FuncoModel::time_embedding(const std::vector<int64_t>& t) const {
  const int64_t B = int64_t(t.size()), D = cfg_.node_dim, half = D / 2;
  Tensor e({B, D});
  for (int64_t b = 0; b < B; ++b)
    for (int64_t i = 0; i < half; ++i) {
      double f = std::exp(-std::log(10000.0) * double(i) / double(half));
      e.data()[b * D + i] = float(std::sin(double(t[size_t(b)]) * f));
      e.data()[b * D + half + i] = float(std::cos(double(t[size_t(b)]) * f));
    }
  return unsqueeze((*time_mlp_)(Var(e)), 1);  // [B, 1, D]
}

Var FuncoModel::denoise(const Var& x_t, const std::vector<int64_t>& t, const Conditioning& c) const {
  const int64_t B = c.rows(), S = kSlots;
  if (x_t.shape() != Shape{B, S, 6} || int64_t(t.size()) != B)
    throw std::invalid_argument("denoise: x_t " + shape_str(x_t.shape()) + " / " + std::to_string(t.size()) +
                                " timesteps for " + std::to_string(B) + " conditioned rows");
  Var valid3(c.valid.reshape({B, S, 1}));
  Tensor key_mask = c.valid.reshape({B, 1, 1, S});
  Var temb = time_embedding(t);
  PartPoses p = compose_poses(x_t, c.ref, c.scale);
  Var g_on = on_geometry(p, c), g_nn = nn_geometry(p, cfg_.length_unit);
  Var h = (c.nodes + (*x_embed)(x_t) + temb) * valid3;
  if (c.units.size() != units_.size()) throw std::invalid_argument("denoise: conditioning was not made by this model's condition()");
  for (size_t u = 0; u < units_.size(); ++u) h = (*units_[u])(h, temb, g_on, g_nn, c.units[u], key_mask, valid3);
  return (*head)((*out_norm_)(h)) * valid3;
}

}  // namespace funco::model
