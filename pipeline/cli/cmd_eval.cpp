// `funco eval --demo`: runs the Simbody grasp protocol on a constructed grasp (the hand's palm facing an
// analytic shape, fingers closed until they touch) and prints the result. `funco bench eval`: CPU seconds
// per simulated grasp (7 s of protocol) against the goal of 0.2 s per grasp per core.
// `funco eval --grasps FILE`: every grasp of a grasp file (docs/formats.md), grouped by hand x object,
// simulated on both cores; per-grasp results (optionally to --out CSV) and success/diversity aggregates. Under
// mpirun the grasps are split over the ranks (docs/scaling.md); rank 0 writes --out and prints.
#include <cstdio>
#include <sstream>


#include "datasets/grasps/text_io.hpp"
#include "datasets/hand/hand_registry.hpp"
#include "datasets/object/object_cache.hpp"
#include "datasets/synth/synthesizer.hpp"
#include "stages/simulate.hpp"
#include "pipeline/core/io.hpp"
#include "stages/eval.hpp"
#include "eval/grasp_seed.hpp"
#include "eval/metrics.hpp"
#include "eval/result_json.hpp"
#include "eval/simulator.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/dist/distributed.hpp"
#include "stages/grasp_files.hpp"

namespace funco::cli {
namespace {

// Prints the stage's result document; --out writes it as JSON (.json) or per-grasp CSV (any other name).
void eval_file(const Globals& g, const std::string& file, const EvalStageOptions& opt, const std::string& out_file) {
  auto [doc, rebuilt, resumed] = run_eval_stage(g.cache_dir(), g.optional_data_dir(), file, opt);
  if (!dist::is_root()) return;  // under mpirun rank 0 gathered the results: it alone writes --out and reports
  std::ostringstream text;
  auto pct = [](const nlohmann::json& v) { return 100 * v.get<double>(); };
  auto mm = [](const nlohmann::json& v) { return v.is_null() ? NAN : v.get<double>(); };
  for (auto& [hand, v] : doc["per_hand"].items()) {
    char line[240];
    double div = v["diversity"].is_null() ? NAN : v["diversity"].get<double>();
    std::snprintf(line, sizeof line, "%-16s success %6.2f %%  (protocol only %6.2f %%)  depth median %.1f mm  diversity %.4f\n",
                  hand.c_str(), pct(v["success"]), pct(v["success_protocol_only"]), mm(v["penetration_mm"]["median"]), div);
    text << line;
  }
  const auto& pen = doc["penetration_mm"];
  text << "mean over hands: " << pct(doc["success"]) << " % of " << doc["count"] << " grasps ("
       << (rebuilt ? "simulated" : "cached")
       << (resumed ? ", " + std::to_string(resumed) + " resumed from an interrupted run" : "") << "): held and at most " << 1000 * doc["max_penetration_m"].get<double>()
       << " mm inside the object at the grasp pose\n";
  text << "  protocol only, not physically valid: " << pct(doc["success_protocol_only"]) << " %\n";
  text << "  depth at the grasp pose (mm): median " << mm(pen["median"]) << ", p90 " << mm(pen["p90"]) << ", max "
       << mm(pen["max"]) << "; at most 2 mm: " << 100 * mm(pen["share_le_2mm"]) << " %\n";
  if (doc.contains("engines"))
    for (auto& [engine, v] : doc["engines"].items()) {
      const auto& a = doc["agreement"][engine];
      text << "  " << engine << ": success " << pct(v["success"]) << " % (protocol only " << pct(v["success_protocol_only"])
           << " %); same verdict as " << doc["engine"].get<std::string>() << " on " << pct(a["success"]) << " % of grasps ("
           << pct(a["held"]) << " % on held alone)\n";
    }
  if (!out_file.empty()) {
    if (fs::path(out_file).extension() == ".json") {
      write_file_atomic(out_file, doc.dump(1) + "\n");
    } else {
      std::ostringstream csv;
      csv << "hand,object,method,success,failure,held,penetration_m,displacement_m,final_x,final_y,final_z,links_in_contact,cpu_s\n";
      for (auto& r : doc["results"]) {
        auto v = [](const nlohmann::json& x) { return x.is_null() ? std::string("nan") : x.dump(); };
        csv << r["hand"].get<std::string>() << "," << r["object"].get<std::string>() << "," << r["method"].get<std::string>() << ","
            << int(r["success"].get<bool>()) << "," << r["failure"].get<std::string>() << "," << int(r["held"].get<bool>()) << ","
            << r["penetration_m"] << "," << v(r["displacement_m"]) << ","
            << v(r["final_position_m"][0]) << "," << v(r["final_position_m"][1]) << "," << v(r["final_position_m"][2]) << ","
            << r["links_in_contact"] << "," << r["cpu_s"] << "\n";
      }
      write_file_atomic(out_file, csv.str());
    }
    text << "results: " << out_file << "\n";
  }
  doc.erase("results");  // the summary goes to stdout; per-grasp results to --out
  doc["resumed"] = resumed;
  emit(g, doc, text.str());
}

Registrar reg("eval", "simulate grasps with the D(R,O) protocol (Simbody; --engine(s) for MuJoCo): --grasps FILE, or --demo on a shape",
              [](CLI::App& sub, Globals& g) {
  static std::string hand = "parametric", shape = "box", file, mode = "validate", out_csv, save, engine;
  static std::vector<std::string> engines;
  static bool demo = false, filter = false, force = false;
  static double perturb_wrist = 0;
  static size_t save_every = 0;
  sub.add_option("--engine", engine, "simbody (the evaluator, default) | mujoco (the cross-check engine)")
      ->check(CLI::IsMember(eval::engine_names()));
  sub.add_option("--engines", engines, "comma-separated engines, e.g. simbody,mujoco: the first gives the verdicts, "
                                       "the others are simulated too and their agreement reported")
      ->delimiter(',')
      ->check(CLI::IsMember(eval::engine_names()));
  sub.add_option("--grasps", file, "grasp file (.csv, .jsonl, .fgs, D(R,O) .pt; docs/formats.md)");
  sub.add_option("--mode", mode, "validate | filter (filter also needs |final position| <= 5 cm)")
      ->check(CLI::IsMember({"validate", "filter"}));
  sub.add_option("--out", out_csv, "write per-grasp results: .json (the full result document) or CSV");
  sub.add_flag("--force", force, "simulate again even when the cached results are fresh");
  sub.add_option("--perturb-wrist", perturb_wrist,
                 "robustness probe: move every wrist this far (m) in a seeded random direction before simulating")
      ->check(CLI::Range(0.0, 1.0));
  sub.add_option("--save-every", save_every, "save the results so far every N grasps (default max(64, 8 x threads x ranks)); "
                                            "an interrupted run resumes from them")
      ->check(CLI::Range(size_t(1), size_t(1) << 30));
  sub.add_option("--hand", hand, "with --demo: hand name (registered) or 'parametric'");
  sub.add_option("--shape", shape, "with --demo: box | sphere | cylinder, or an object of the split (ycb+lemon)");
  sub.add_flag("--demo", demo, "simulate one grasp constructed by the approach seed");
  sub.add_flag("--filter", filter, "same as --mode filter");
  sub.add_option("--save", save, "with --demo: also write the constructed grasp as a grasp file");
  sub.callback([&g] {
    if (!engine.empty() && !engines.empty()) throw InputError("eval: give --engine or --engines, not both");
    EvalStageOptions eo;
    eo.filter_mode = filter || mode == "filter";
    eo.jobs = g.jobs, eo.force = force, eo.perturb_wrist_m = perturb_wrist, eo.save_every = save_every;
    if (!engine.empty()) eo.engines = {engine};
    if (!engines.empty()) eo.engines = engines;
    if (!file.empty()) return eval_file(g, file, eo, out_csv);
    if (!demo) throw InputError("eval: give --grasps FILE or --demo");
    if (dist::size() > 1) throw InputError("eval: --demo runs in one process; under mpirun give --grasps FILE");
    if (!engine.empty() || !engines.empty()) throw InputError("eval: --demo runs the evaluator (Simbody); --engine/--engines need --grasps");
    auto data = hand == "parametric" ? std::filesystem::path() : g.data_dir();
    auto h = load_hand(data, hand);
    eval::SimOptions opt;
    opt.filter_mode = filter;
    std::shared_ptr<const eval::ContactShape> object_shape;
    if (shape.find('+') == std::string::npos) object_shape = eval::make_demo_shape(shape);
    else object_shape = std::make_shared<eval::GridShape>(
             std::make_shared<const object::ObjectModel>(object::load_object(g.cache_dir(), g.data_dir(), shape)));
    eval::GraspSimulator sim(h.model, h.functional, object_shape, opt);
    auto grasp = eval::approach_grasp(sim);
    if (!save.empty()) {
      grasps::GraspRecord rec;
      rec.hand = hand;
      rec.object = shape.find('+') == std::string::npos ? "shape+" + shape : shape;
      rec.T_w = grasp.T_w.iso();
      rec.q = grasp.q;
      rec.method = "approach-seed";
      write_hand_grasps(save, {rec}, g.optional_data_dir());
    }
    eval::pin_blas_threads();
    auto r = sim.simulate(grasp.T_w, grasp.q);
    nlohmann::json out = eval::result_json(r);
    out["hand"] = hand;
    out["shape"] = sim.shape().name();
    out["object_mass_kg"] = sim.object_mass().mass;
    out["samples"] = sim.sample_count();
    std::ostringstream text;
    text << hand << " on " << sim.shape().name() << ": " << (r.success ? "HELD" : "FAILED (" + r.failure + ")")
         << (r.held ? ", held" : ", not held") << ", " << r.penetration * 1000 << " mm deep at the grasp pose ("
         << (r.penetration_link.empty() ? "none" : r.penetration_link + (r.penetration_object_side ? ", object side" : ", hand side"))
         << "), displacement "
         << r.displacement * 1000 << " mm, " << r.links_in_contact << " links in contact, "
         << r.cpu_seconds << " s CPU for " << r.simulated_seconds << " s simulated\n";
    emit(g, out, text.str());
  });
});

// CPU seconds per 7 s protocol. With data: allegro, shadowhand and barrett on two YCB objects, synthesised
// candidates in filter mode (the grasps stage's workload), each grasp also run with the held joints not welded
// (the baseline, interleaved so that machine load hits both alike). Without data: the parametric hand on two
// analytic shapes, approach seeds.
std::vector<BenchResult> bench_eval(const Globals& g) {
  eval::pin_blas_threads();
  const double goal = 0.2;
  auto data = g.optional_data_dir();
  struct Case {
    std::string hand, object;
  };
  std::vector<Case> cases;
  if (!data.empty()) {
    for (const auto& h : hand_split().seen)  // the training hands (datasets/hand_split.yaml)
      for (const char* o : {"ycb+mustard_bottle", "ycb+pear"}) cases.push_back({h, o});
  } else {
    std::fprintf(stderr, "bench eval: no data folder, parametric hand on analytic shapes only\n");
    cases = {{"parametric", "shape+box"}, {"parametric", "shape+cylinder"}};
  }
  std::vector<BenchResult> out;
  double total_cpu = 0, total_base = 0;
  int total = 0, held = 0, agree = 0;
  for (const auto& c : cases) {
    LoadedHand h = load_hand(data, c.hand);
    std::shared_ptr<const object::ObjectModel> model;  // a real object: loaded once for the simulator and the synthesiser
    if (!data.empty()) model = std::make_shared<const object::ObjectModel>(object_model(g.cache_dir(), data, c.object));
    std::shared_ptr<const eval::ContactShape> shape =
        model ? std::make_shared<eval::GridShape>(model) : eval::object_shape(g.cache_dir(), data, c.object);
    eval::SimOptions welded, unwelded;
    welded.filter_mode = unwelded.filter_mode = true;
    unwelded.weld_held_joints = false;
    eval::GraspSimulator sim(h.model, h.functional, shape, welded), base(h.model, h.functional, shape, unwelded);
    std::vector<eval::GraspInput> grasps;
    if (data.empty()) {
      for (double off : {0.0, 0.01}) {
        eval::SeedOptions so;
        so.forward_offset = off;
        grasps.push_back(eval::approach_grasp(sim, so));
      }
    } else {
      synth::SynthOptions so;
      so.jobs = 1;
      synth::GraspSynthesizer syn(h.model, h.functional, *model, so);
      for (auto& r : syn.generate(6, 7)) grasps.push_back({Pose::from(r.T_w), r.q});
    }
    if (grasps.empty()) continue;
    sim.simulate(grasps[0].T_w, grasps[0].q);  // warm-up
    double cpu = 0, cpu_base = 0;
    for (auto& gr : grasps) {
      auto r = sim.simulate(gr.T_w, gr.q);
      auto rb = base.simulate(gr.T_w, gr.q);
      cpu += r.cpu_seconds, cpu_base += rb.cpu_seconds;
      held += r.success, agree += r.success == rb.success;
      ++total;
      std::fprintf(stderr, "bench eval: %s/%s %s, %.3f s CPU (unwelded %s, %.3f s)\n", c.hand.c_str(), c.object.c_str(),
                   r.success ? "held" : r.failure.c_str(), r.cpu_seconds, rb.success ? "held" : rb.failure.c_str(), rb.cpu_seconds);
    }
    total_cpu += cpu, total_base += cpu_base;
    const double n = double(grasps.size());
    out.push_back({"cpu per grasp (7 s protocol): " + c.hand + "/" + c.object, cpu / n, "s", cpu_base / n, cpu / cpu_base});
  }
  if (total) {
    out.push_back({"cpu per grasp, all (baseline: unwelded held joints)", total_cpu / total, "s", total_base / total, total_cpu / total_base});
    out.push_back({"cpu per grasp, all vs the goal", total_cpu / total, "s", goal, total_cpu / total / goal});
    out.push_back({"grasps held", double(held) / total, "fraction", std::nullopt, std::nullopt});
    out.push_back({"same outcome as unwelded", double(agree) / total, "fraction", std::nullopt, std::nullopt});
  }
  return out;
}

BenchRegistrar breg("eval", bench_eval);

}  // namespace
}  // namespace funco::cli
