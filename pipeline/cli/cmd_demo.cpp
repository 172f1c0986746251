// `funco demo`: the main job on an embedded default, as far as the pipeline stands: builds the functional-part
// tensors of the built-in parametric hand (and of every annotated real hand when the data folder is present),
// renders each annotation, simulates constructed grasps of the parametric hand on three analytic objects with
// the D(R,O) protocol, renders them and writes out/demo/README.md. Generation joins it with the model.
#include <sstream>

#include "datasets/hand/hand_registry.hpp"
#include "eval/grasp_seed.hpp"
#include "eval/simulator.hpp"
#include "models/hand/grasp_render.hpp"
#include "models/hand/hand_render.hpp"
#include "models/render/canvas.hpp"
#include "pipeline/cli/command.hpp"
#include "pipeline/core/io.hpp"
#include "stages/hands.hpp"

namespace funco::cli {
namespace {

Registrar demo_cmd("demo", "run the main job on the embedded default and write a small report", [](CLI::App& sub, Globals& g) {
  static std::string out = "out/demo";
  sub.add_option("--out", out, "output folder")->capture_default_str();
  sub.callback([&g] {
    fs::path dir(out), data = g.optional_data_dir();
    std::vector<std::string> hands = {"parametric"};
    if (!data.empty())
      for (auto& h : registered_hands()) hands.push_back(h);
    else
      std::cerr << "demo: no data folder found; using the built-in parametric hand only\n";
    auto results = run_hands_stage(g.cache_dir(), data, hands, {}, g.jobs);
    std::ostringstream md;
    md << "# FunCo-Grasp demo\n\nFunctional hands built from one annotation file each (parts coloured by digit, "
          "interaction regions as dots, canonical frames as forward/closing/lateral axes).\n\n"
          "| hand | dof | parts | graph edges | max frame orthonormality error | render |\n|---|---|---|---|---|---|\n";
    nlohmann::json js = {{"out", dir.string()}, {"hands", nlohmann::json::array()}};
    for (auto& r : results) {
      LoadedHand h = load_hand(data, r.hand);
      std::string png = "hands/" + r.hand + ".png";
      fs::create_directories(dir / "hands");
      write_png((dir / png).string(), render_functional_hand(h.model, h.functional, h.functional.q_canon));
      md << "| " << r.hand << " | " << r.tensors.dof << " | " << r.tensors.valid_count() << " | " << r.tensors.edges.size() / 2
         << " | " << r.tensors.max_ortho_error << " | ![" << r.hand << "](" << png << ") |\n";
      js["hands"].push_back({{"name", r.hand}, {"render", (dir / png).string()}, {"valid_parts", r.tensors.valid_count()}});
    }
    // Simulated grasps (constructed by closing the fingers onto the object, not generated).
    md << "\n## Simulated grasps (D(R,O) protocol: 1 s closing, six 1 s pushes, success = displacement <= 2 cm)\n\n"
          "| hand | object | result | displacement (mm) | links in contact | CPU (s) | render |\n|---|---|---|---|---|---|---|\n";
    LoadedHand p = load_hand({}, "parametric");
    eval::pin_blas_threads();
    js["grasps"] = nlohmann::json::array();
    for (const char* shape : {"box", "cylinder", "sphere"}) {
      eval::GraspSimulator sim(p.model, p.functional, eval::make_demo_shape(shape));
      auto grasp = eval::approach_grasp(sim);
      auto r = sim.simulate(grasp.T_w, grasp.q);
      auto mesh = sim.shape().mesh();
      std::string png = std::string("grasps/parametric_") + shape + ".png";
      fs::create_directories(dir / "grasps");
      write_png((dir / png).string(), render_grasp(p.model, grasp.T_w, grasp.q, mesh.vertices, mesh.triangles,
                                                   std::string("parametric on ") + shape + (r.success ? ": held" : ": failed")));
      md << "| parametric | " << sim.shape().name() << " | " << (r.success ? "held" : "failed: " + r.failure) << " | "
         << r.displacement * 1000 << " | " << r.links_in_contact << " | " << r.cpu_seconds << " | ![" << shape << "](" << png << ") |\n";
      js["grasps"].push_back({{"object", sim.shape().name()}, {"success", r.success}, {"displacement_m", r.displacement}});
    }
    write_file_atomic(dir / "README.md", md.str());
    emit(g, js, "demo: wrote " + (dir / "README.md").string() + " with " + std::to_string(results.size()) + " hands\n");
  });
});

}  // namespace
}  // namespace funco::cli
