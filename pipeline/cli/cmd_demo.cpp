// `funco demo`: the main job on an embedded default. Today it runs the hand stage end to end: builds the
// functional-part tensors of the built-in parametric hand (and of every annotated real hand when the data folder
// is present), renders each annotation and writes a short Markdown summary. Later stages join it as they land.
#include <sstream>

#include "datasets/hand/hand_registry.hpp"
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
    write_file_atomic(dir / "README.md", md.str());
    emit(g, js, "demo: wrote " + (dir / "README.md").string() + " with " + std::to_string(results.size()) + " hands\n");
  });
});

}  // namespace
}  // namespace funco::cli
