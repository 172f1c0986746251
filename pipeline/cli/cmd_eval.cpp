// `funco eval --demo`: runs the Simbody grasp protocol on a constructed grasp (the hand's palm facing an
// analytic shape, fingers closed until they touch) and prints the result. `funco bench eval`: CPU seconds
// per simulated grasp (7 s of protocol) against the goal of 0.2 s per grasp per core.
// Grasp files (`--grasps FILE`) come with the grasp-file format of datasets/grasps.
#include <cstdio>
#include <sstream>

#include "datasets/hand/hand_registry.hpp"
#include "eval/grasp_seed.hpp"
#include "eval/metrics.hpp"
#include "eval/simulator.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/core/error.hpp"

namespace funco::cli {
namespace {

nlohmann::json to_json(const eval::SimResult& r) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"success", r.success},
          {"failure", r.failure},
          {"displacement_m", num(r.displacement)},
          {"closing_displacement_m", num(r.closing_displacement)},
          {"final_position_m", {num(r.final_position.x()), num(r.final_position.y()), num(r.final_position.z())}},
          {"start_penetration_m", r.start_penetration},
          {"contacts_after_closing", r.contacts_after_closing},
          {"links_in_contact", r.links_in_contact},
          {"contacts_final", r.contacts_final},
          {"simulated_s", r.simulated_seconds},
          {"cpu_s", r.cpu_seconds}};
}

Registrar reg("eval", "simulate grasps with the D(R,O) protocol (Simbody); --demo: a constructed grasp on a shape",
              [](CLI::App& sub, Globals& g) {
  static std::string hand = "parametric", shape = "box";
  static bool demo = false, filter = false;
  sub.add_option("--hand", hand, "hand name (registered) or 'parametric'");
  sub.add_option("--shape", shape, "box | sphere | cylinder");
  sub.add_flag("--demo", demo, "simulate one grasp constructed by the approach seed");
  sub.add_flag("--filter", filter, "filter mode: also require |final position| <= 5 cm");
  sub.callback([&g] {
    if (!demo) throw InputError("eval: grasp files are not supported yet; use --demo");
    auto data = hand == "parametric" ? std::filesystem::path() : g.data_dir();
    auto h = load_hand(data, hand);
    eval::SimOptions opt;
    opt.filter_mode = filter;
    eval::GraspSimulator sim(h.model, h.functional, eval::make_demo_shape(shape), opt);
    auto grasp = eval::approach_grasp(sim);
    eval::pin_blas_threads();
    auto r = sim.simulate(grasp.T_w, grasp.q);
    nlohmann::json out = to_json(r);
    out["hand"] = hand;
    out["shape"] = sim.shape().name();
    out["object_mass_kg"] = sim.object_mass().mass;
    out["samples"] = sim.sample_count();
    std::ostringstream text;
    text << hand << " on " << sim.shape().name() << ": " << (r.success ? "HELD" : "FAILED (" + r.failure + ")")
         << ", displacement " << r.displacement * 1000 << " mm, " << r.links_in_contact << " links in contact, "
         << r.cpu_seconds << " s CPU for " << r.simulated_seconds << " s simulated\n";
    emit(g, out, text.str());
  });
});

// CPU seconds per 7 s protocol, per hand x shape (parametric always; real hands when data is present).
std::vector<BenchResult> bench_eval(const Globals& g) {
  eval::pin_blas_threads();
  const double goal = 0.2;
  std::vector<std::string> hands = {"parametric"};
  auto data = g.optional_data_dir();
  if (!data.empty()) hands.insert(hands.end(), {"allegro", "shadowhand", "barrett"});
  else std::fprintf(stderr, "bench eval: no data folder, parametric hand only\n");
  std::vector<BenchResult> out;
  double total_cpu = 0;
  int total = 0, held = 0;
  for (const auto& name : hands) {
    LoadedHand h;
    try {
      h = load_hand(data, name);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bench eval: %s skipped (%s)\n", name.c_str(), e.what());
      continue;
    }
    for (const char* shape : {"box", "cylinder"}) {
      eval::GraspSimulator sim(h.model, h.functional, eval::make_demo_shape(shape));
      std::vector<eval::GraspInput> grasps;
      for (double off : {0.0, 0.01}) {
        eval::SeedOptions so;
        so.forward_offset = off;
        grasps.push_back(eval::approach_grasp(sim, so));
      }
      sim.simulate(grasps[0].T_w, grasps[0].q);  // warm-up
      double cpu = 0;
      for (auto& gr : grasps) {
        auto r = sim.simulate(gr.T_w, gr.q);
        cpu += r.cpu_seconds;
        held += r.success;
        ++total;
        std::fprintf(stderr, "bench eval: %s/%s %s, %.3f s CPU, %d samples\n", name.c_str(), shape,
                     r.success ? "held" : r.failure.c_str(), r.cpu_seconds, sim.sample_count());
      }
      total_cpu += cpu;
      double per = cpu / double(grasps.size());
      out.push_back({"cpu per grasp (7 s simulated): " + name + "/" + shape, per, "s", goal, per / goal});
    }
  }
  if (total) {
    out.push_back({"cpu per grasp, all", total_cpu / total, "s", goal, total_cpu / total / goal});
    out.push_back({"seed grasps held", double(held) / total, "fraction", std::nullopt, std::nullopt});
  }
  return out;
}

BenchRegistrar breg("eval", bench_eval);

}  // namespace
}  // namespace funco::cli
