// `funco report` tables, plots and renders from hand-written result files (no simulator run): every number
// checked here is counted by hand in the comments next to the fixture.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "datasets/hand/hand_registry.hpp"
#include "eval/plots.hpp"
#include "eval/report.hpp"
#include "models/render/canvas.hpp"
#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"
#include "pipeline/core/paths.hpp"

namespace funco::eval {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

json rec(const std::string& method, const std::string& hand, const std::string& object, bool ok, json disp,
         const std::string& failure, std::vector<double> t, std::vector<double> q) {
  return {{"hand", hand}, {"object", object}, {"method", method}, {"success", ok}, {"failure", failure},
          {"held", ok}, {"penetration_m", 0.001},
          {"displacement_m", disp}, {"final_position_m", {0.0, 0.0, 0.0}}, {"links_in_contact", 3}, {"cpu_s", 0.1},
          {"t", t}, {"quat_wxyz", {1, 0, 0, 0}}, {"q", q}};
}

int parametric_dof() {
  static int dof = load_hand("", "parametric").model.dof();
  return dof;
}
std::vector<double> pq(double v) { return std::vector<double>(size_t(parametric_dof()), v); }

// Method "funco" (funco.json):
//   allegro  ycb+lemon  S S       -> 1     allegro  shape+box  S F -> 0.5   => allegro 0.75 (3/4)
//   leaphand ycb+lemon  F(null)   -> 0     leaphand shape+box  S   -> 1     => leaphand 0.5 (1/2)
//   parametric shape+box S F      -> 0.5                                    => parametric 0.5 (1/2)
//   mean over hands (0.75 + 0.5 + 0.5) / 3 = 58.3 %, seen 75.0, unseen 50.0; 5 / 8 grasps.
//   The failed allegro box grasp held but is 9 mm deep ("penetration"): protocol only, allegro 1.0, seen 100.0,
//   mean (1 + 0.5 + 0.5) / 3 = 66.7 %. Depths (mm) 1 x 7 and 9: mean 2.0, median 1.0, p90 3.4, 87.5 % at most 2 mm.
// Method "dro" (dro.json, empty method -> the file stem):
//   allegro ycb+lemon F -> 0, shape+box S -> 1 => 0.5; leaphand shape+box F F => 0; parametric shape+sphere S S => 1
//   mean (0.5 + 0 + 1) / 3 = 50.0 %, seen 50.0, unseen 0.0; 3 / 6 grasps.
struct Fixture {
  fs::path dir, funco, dro;
};
Fixture write_fixture() {
  Fixture f;
  f.dir = make_temp_dir("report");
  json a = {{"grasps", "g.bin"}, {"mode", "validate"}, {"results", json::array()}};
  auto& ra = a["results"];
  ra.push_back(rec("funco", "allegro", "ycb+lemon", true, 0.004, "", {0.01, 0.02, 0.10}, {0.1, 0.2}));
  ra.push_back(rec("funco", "allegro", "ycb+lemon", true, 0.010, "", {0.03, 0.02, 0.12}, {0.3, 0.2}));
  ra.push_back(rec("funco", "allegro", "shape+box", true, 0.003, "", {0.05, 0.05, 0.11}, {0.5, 0.6}));
  ra.push_back(rec("funco", "allegro", "shape+box", false, 0.006, "penetration", {0, 0, 0.1}, {0, 0}));
  ra.back()["held"] = true;  // held, but 9 mm deep: not valid
  ra.back()["penetration_m"] = 0.009;
  ra.push_back(rec("funco", "leaphand", "ycb+lemon", false, nullptr, "nan", {0, 0, 0.1}, {0, 0}));
  ra.push_back(rec("funco", "leaphand", "shape+box", true, 0.001, "", {0, 0, 0.1}, {0, 0}));
  ra.push_back(rec("funco", "parametric", "shape+box", true, 0.005, "", {0, 0, 0.09}, pq(0.2)));
  ra.push_back(rec("funco", "parametric", "shape+box", false, 0.050, "displaced", {0, 0.01, 0.09}, pq(0.4)));
  json b = {{"grasps", "g.bin"}, {"mode", "validate"}, {"results", json::array()}};
  auto& rb = b["results"];
  rb.push_back(rec("", "allegro", "ycb+lemon", false, 0.025, "displaced", {0, 0, 0.1}, {0, 0}));
  rb.push_back(rec("", "allegro", "shape+box", true, 0.002, "", {0, 0, 0.1}, {0, 0}));
  rb.push_back(rec("", "leaphand", "shape+box", false, nullptr, "exploded", {0, 0, 0.1}, {0, 0}));
  rb.push_back(rec("", "leaphand", "shape+box", false, 0.1, "displaced", {0, 0, 0.1}, {0, 0}));
  rb.push_back(rec("", "parametric", "shape+sphere", true, 0.001, "", {0, 0, 0.08}, pq(0.1)));
  rb.push_back(rec("", "parametric", "shape+sphere", true, 0.002, "", {0, 0, 0.08}, pq(0.3)));
  f.funco = f.dir / "funco.json";
  f.dro = f.dir / "dro.json";
  write_file_atomic(f.funco, a.dump());
  write_file_atomic(f.dro, b.dump());
  return f;
}

std::vector<ResultRecord> load_both(const Fixture& f) {
  auto r = load_results(f.funco);
  auto r2 = load_results(f.dro);
  r.insert(r.end(), r2.begin(), r2.end());
  return r;
}

TEST(Report, AltTextIsOneEscapedLine) {
  EXPECT_EQ(markdown_alt_text("allegro / ycb+lemon: simulator error\n[CPODES ERROR]  CPode\n  at t = 3 \\ h\n"),
            "allegro / ycb+lemon: simulator error \\[CPODES ERROR\\] CPode at t = 3 \\\\ h");
}

// A hand the split does not list ("zeta", a user's) is unseen: it lands in the "Unseen mean".
TEST(Report, HandsAreOrderedSeenUnseenOthers) {
  EXPECT_EQ(order_hands({"zeta", "revo2", "allegro", "parametric", "leaphand", "shadowhand", "allegro", "alpha"}),
            (std::vector<std::string>{"allegro", "shadowhand", "leaphand", "revo2", "alpha", "zeta", "parametric"}));
  EXPECT_EQ(hand_group("barrett"), HandGroup::seen);
  EXPECT_EQ(hand_group("dclaw"), HandGroup::unseen);
  EXPECT_EQ(hand_group("zeta"), HandGroup::unseen);
  EXPECT_EQ(hand_group("parametric"), HandGroup::other);
}

TEST(Report, TablesMatchHandCounts) {
  Fixture f = write_fixture();
  auto recs = load_both(f);
  ASSERT_EQ(recs.size(), 14u);
  EXPECT_EQ(recs.back().method, "dro");  // empty method -> file stem
  EXPECT_TRUE(std::isnan(recs[4].sim.displacement));
  ReportData d = summarize_report(recs, "T");
  EXPECT_EQ(d.methods, (std::vector<std::string>{"funco", "dro"}));
  EXPECT_EQ(d.hands, (std::vector<std::string>{"allegro", "leaphand", "parametric"}));
  EXPECT_EQ(d.objects, (std::vector<std::string>{"shape+box", "shape+sphere", "ycb+lemon"}));
  const MethodStats& a = d.stats[0];
  EXPECT_DOUBLE_EQ(a.success.per_hand.at("allegro"), 0.75);
  EXPECT_DOUBLE_EQ(a.success.per_hand.at("leaphand"), 0.5);
  EXPECT_DOUBLE_EQ(a.success.mean_over_hands, 1.75 / 3);
  EXPECT_DOUBLE_EQ(a.seen_mean, 0.75);
  EXPECT_DOUBLE_EQ(a.unseen_mean, 0.5);
  EXPECT_EQ(a.grasps.at("allegro"), 4u);
  EXPECT_EQ(a.successes.at("allegro"), 3u);
  EXPECT_DOUBLE_EQ(a.protocol_only.per_hand.at("allegro"), 1.0);
  EXPECT_DOUBLE_EQ(a.protocol_only.mean_over_hands, 2.0 / 3);
  EXPECT_DOUBLE_EQ(a.protocol_only_seen_mean, 1.0);
  EXPECT_DOUBLE_EQ(a.protocol_only_unseen_mean, 0.5);
  EXPECT_EQ(a.penetration.n, 8u);
  EXPECT_DOUBLE_EQ(a.penetration.mean, 2.0);
  EXPECT_DOUBLE_EQ(a.penetration.median, 1.0);
  EXPECT_NEAR(a.penetration.p90, 3.4, 1e-12);
  EXPECT_DOUBLE_EQ(a.penetration.max, 9.0);
  EXPECT_DOUBLE_EQ(a.penetration.share_le_2mm, 0.875);
  const MethodStats& b = d.stats[1];
  EXPECT_DOUBLE_EQ(b.success.mean_over_hands, 0.5);
  EXPECT_DOUBLE_EQ(b.unseen_mean, 0.0);
  EXPECT_EQ(b.grasps.count("leaphand"), 1u);
  EXPECT_EQ(b.displacement.at("leaphand").n, 1u);  // the exploded run has no displacement

  // Diversity of funco/allegro: three successes, identity rotations -> rotation dimensions have std 0.
  // Independent sample std per dimension of [t, 0, 0, 0, q].
  std::vector<std::vector<double>> cols = {{0.01, 0.03, 0.05}, {0.02, 0.02, 0.05}, {0.10, 0.12, 0.11},
                                           {0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0.1, 0.3, 0.5}, {0.2, 0.2, 0.6}};
  double sum = 0;
  for (auto& c : cols) {
    double m = (c[0] + c[1] + c[2]) / 3, v = 0;
    for (double x : c) v += (x - m) * (x - m);
    sum += std::sqrt(v / 2);
  }
  EXPECT_NEAR(a.diversity.at("allegro"), sum / 8, 1e-12);
  EXPECT_TRUE(std::isnan(a.diversity.at("leaphand")));  // one success

  // Displacement of funco, all hands: finite {0.004, 0.010, 0.003, 0.030, 0.001, 0.005, 0.050} -> median 0.005.
  EXPECT_EQ(a.displacement_all.n, 7u);
  EXPECT_DOUBLE_EQ(a.displacement_all.median, 0.005);
}

TEST(Report, MarkdownAndHtmlShowTheNumbers) {
  Fixture f = write_fixture();
  ReportOptions opt;
  opt.title = "Fixture report";
  opt.renders = 0;
  fs::path out = f.dir / "out";
  auto r = write_report({f.funco, f.dro}, out, opt);
  std::string md = read_file(out / "report.md"), html = read_file(out / "report.html");
  EXPECT_NE(md.find("# Fixture report"), std::string::npos);
  // Success table rows: hands, seen mean, unseen mean, mean over hands.
  EXPECT_NE(md.find("| funco | 75.0 | 50.0 | 50.0 | 75.0 | 50.0 | 58.3 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| dro | 50.0 | 0.0 | 100.0 | 50.0 | 0.0 | 50.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| funco | 3 / 4 | 1 / 2 | 1 / 2 | 5 / 8 |"), std::string::npos) << md;
  // Start-rule table: 1 of 8 funco grasps starts deeper than 5 mm; seen, unseen, mean.
  EXPECT_NE(md.find("| funco | 100.0 | 50.0 | 66.7 |"), std::string::npos) << md;  // protocol only
  EXPECT_NE(md.find("| dro | 50.0 | 0.0 | 50.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| funco | 2.0 | 1.0 | 3.4 | 9.0 | 87.5 |"), std::string::npos) << md;  // penetration
  EXPECT_NE(md.find("| dro | 1 / 2 | 0 / 2 | 2 / 2 | 3 / 6 |"), std::string::npos) << md;
  // Per-object row of funco, shape+box: allegro 1/2, leaphand 1/1, parametric 1/2 -> mean 66.7.
  EXPECT_NE(md.find("| shape+box | 50.0 (1/2) | 100.0 (1/1) | 50.0 (1/2) | 66.7 |"), std::string::npos) << md;
  // Displacement quantiles (cm) of funco, all: min 0.10, median 0.50, max 5.00.
  EXPECT_NE(md.find("| funco | all | 7 | 0.10 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 0.50 |"), std::string::npos);
  EXPECT_NE(md.find("mixed state units"), std::string::npos);
  EXPECT_NE(md.find("plots/success_per_hand.png"), std::string::npos);
  EXPECT_NE(html.find("<td>58.3</td>"), std::string::npos);
  EXPECT_NE(html.find("<td>5 / 8</td>"), std::string::npos);
  EXPECT_NE(html.find("<style>"), std::string::npos);
  EXPECT_NE(html.find("<img src=\"plots/displacement_hist.png\""), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  fs::remove_all(f.dir);
}

// Non-white pixels of the colour of series 0: the bars / histogram line are drawn.
int coloured_pixels(const cv::Mat& img, const cv::Scalar& c) {
  int n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      auto p = img.at<cv::Vec3b>(y, x);
      n += p[0] == int(c[0]) && p[1] == int(c[1]) && p[2] == int(c[2]);
    }
  return n;
}

TEST(Report, PlotsArePngsOfTheStatedSize) {
  Fixture f = write_fixture();
  ReportOptions opt;
  opt.renders = 0;
  fs::path out = f.dir / "out";
  write_report({f.funco, f.dro}, out, opt);
  for (const char* name : {"plots/success_per_hand.png", "plots/displacement_hist.png"}) {
    cv::Mat img = cv::imread((out / name).string());
    ASSERT_FALSE(img.empty()) << name;
    EXPECT_EQ(img.cols, 900);
    EXPECT_EQ(img.rows, 480);
    EXPECT_GT(coloured_pixels(img, palette(0)), 600) << name;
    EXPECT_GT(coloured_pixels(img, palette(1)), 600) << name;
  }
  // Bar height is proportional to the value: funco allegro 75 % vs parametric 50 %.
  cv::Mat bars = plot_grouped_bars({"a", "b"}, {"m"}, {{1.0, 0.5}}, "t", "y", 400, 300);
  EXPECT_EQ(bars.cols, 400);
  int full = 0, half = 0;
  for (int y = 0; y < bars.rows; ++y) {
    auto at = [&](int x) { auto p = bars.at<cv::Vec3b>(y, x); return cv::Scalar(p[0], p[1], p[2]) == palette(0); };
    full += at(70 + 310 / 4), half += at(70 + 3 * 310 / 4);
  }
  EXPECT_NEAR(double(half) / full, 0.5, 0.02);
  EXPECT_THROW(plot_grouped_bars({"a"}, {"m"}, {{1.0, 0.5}}, "t", "y"), InputError);
  fs::remove_all(f.dir);
}

TEST(Report, HistogramCountsBinsAndClampsTheTail) {
  // Bins of width 2.5 over [0, 10]: 0.1, 2.4, -1 -> bin 0; 2.5 -> bin 1; 11 -> last bin; NaN dropped.
  EXPECT_EQ(histogram_counts({0.1, 2.4, 2.5, 11, -1, NAN}, 10, 4), (std::vector<size_t>{3, 1, 0, 1}));
}

TEST(Report, MalformedFilesNameTheFileAndProblem) {
  fs::path dir = make_temp_dir("report_bad");
  auto expect_error = [&](const std::string& name, const std::string& body, const std::string& what) {
    fs::path p = dir / name;
    write_file_atomic(p, body);
    try {
      load_results(p);
      ADD_FAILURE() << "no error for " << name;
    } catch (const InputError& e) {
      std::string m = e.what();
      EXPECT_NE(m.find(p.string()), std::string::npos) << m;
      EXPECT_NE(m.find(what), std::string::npos) << m;
    }
  };
  expect_error("trunc.json", "{\"results\": [", "not valid JSON");
  expect_error("noresults.json", "{\"grasps\": \"x\"}", "missing \"results\" array");
  expect_error("nosuccess.json", "{\"results\": [{\"hand\": \"allegro\", \"object\": \"o\"}]}", "results[0].success");
  expect_error("badquat.json",
               "{\"results\": [{\"hand\": \"a\", \"object\": \"o\", \"success\": true, \"held\": true, "
               "\"penetration_m\": 0, \"t\": [0,0,0], \"quat_wxyz\": [0,0,0,0], \"q\": []}]}",
               "results[0].quat_wxyz");
  expect_error("old.json",  // simulator version 3 wrote neither: its success was the protocol's alone
               "{\"results\": [{\"hand\": \"a\", \"object\": \"o\", \"success\": true, \"t\": [0,0,0], "
               "\"quat_wxyz\": [1,0,0,0], \"q\": []}]}",
               "run funco eval again");
  EXPECT_THROW(load_results(dir / "absent.json"), InputError);
  EXPECT_THROW(write_report({dir / "absent.json"}, dir / "out", {}), InputError);
  // An output path that is a regular file: InputError naming it.
  write_file_atomic(dir / "ok.json", json({{"results", {rec("m", "allegro", "o", true, 0.001, "", {0, 0, 0}, {0})}}}).dump());
  write_file_atomic(dir / "a_file", "x");
  try {
    write_report({dir / "ok.json"}, dir / "a_file", {});
    ADD_FAILURE() << "no error for an output path that is a file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("a_file"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(Report, RendersParametricShapeGraspsWithoutData) {
  Fixture f = write_fixture();
  ReportOptions opt;
  opt.renders = 4;
  fs::path out = f.dir / "out";
  auto r = write_report({f.funco}, out, opt);
  // Without data only funco's two parametric / shape+box grasps can be drawn; the other 6 are noted.
  ASSERT_EQ(r.notes.size(), 1u);
  EXPECT_NE(r.notes[0].find("6 grasp(s) not considered"), std::string::npos) << r.notes[0];
  EXPECT_TRUE(fs::exists(out / "renders/grasp_1.png"));
  EXPECT_FALSE(fs::exists(out / "renders/grasp_2.png"));
  EXPECT_NE(read_file(out / "report.html").find("needs the data folder"), std::string::npos);

  // Only the parametric / shape+box grasps: both render without the data folder.
  json only = {{"results", json::array()}};
  only["results"].push_back(rec("funco", "parametric", "shape+box", true, 0.005, "", {0, 0, 0.09}, pq(0.2)));
  only["results"].push_back(rec("funco", "parametric", "shape+box", false, 0.05, "displaced", {0, 0.01, 0.09}, pq(0.4)));
  fs::path p = f.dir / "param.json";
  write_file_atomic(p, only.dump());
  fs::path out2 = f.dir / "out2";
  auto r2 = write_report({p}, out2, opt);
  EXPECT_TRUE(r2.notes.empty()) << r2.notes.front();
  for (const char* name : {"renders/grasp_0.png", "renders/grasp_1.png"}) {
    cv::Mat img = cv::imread((out2 / name).string());
    ASSERT_FALSE(img.empty()) << name;
    EXPECT_GT(img.cols, 100);
  }
  std::string md = read_file(out2 / "report.md");
  EXPECT_NE(md.find("renders/grasp_1.png"), std::string::npos);
  EXPECT_NE(md.find("failed (displaced)"), std::string::npos);
  fs::remove_all(f.dir);
}

// The report's 3D page (eval/viewer.hpp) in a real browser: headless Chromium (`make deps` installs Debian's
// chromium) loads it from file://, the page reports no error and a first frame, and the screenshot shows the object
// (orange) and the hand. Without a browser the test says so and skips.
TEST(Report, TheViewerPageRendersInAHeadlessBrowser) {
  std::string browser;
  for (const char* b : {"chromium", "chromium-browser", "google-chrome"})
    if (std::system(("command -v " + std::string(b) + " >/dev/null 2>&1").c_str()) == 0) {
      browser = b;
      break;
    }
  if (browser.empty()) GTEST_SKIP() << "no chromium on PATH (make deps installs Debian's chromium): the 3D page is not tested";
  const fs::path dir = make_temp_dir("viewer_browser");
  json only = {{"results", json::array()}};
  only["results"].push_back(rec("funco", "parametric", "shape+box", true, 0.005, "", {0, -0.04, 0.0}, pq(0.3)));
  write_file_atomic(dir / "r.json", only.dump());
  ReportOptions opt;
  opt.renders = 1;
  write_report({dir / "r.json"}, dir / "report", opt);
  ASSERT_TRUE(fs::exists(dir / "report/viewer.html"));
  ASSERT_TRUE(fs::exists(dir / "report/viewer/three.min.js"));
  EXPECT_NE(read_file(dir / "report/report.md").find("[viewer.html](viewer.html)"), std::string::npos);
  const std::string run = browser + " --headless --no-sandbox --disable-gpu --disable-dev-shm-usage --use-angle=swiftshader --enable-unsafe-swiftshader"
                          " --window-size=800,600 --virtual-time-budget=20000 --hide-scrollbars ";
  const std::string page = "file://" + fs::absolute(dir / "report/viewer.html").string();
  ASSERT_EQ(std::system((run + "--dump-dom " + page + " > " + (dir / "dom.html").string() + " 2> " + (dir / "log.txt").string()).c_str()), 0)
      << read_file(dir / "log.txt");
  const std::string dom = read_file(dir / "dom.html");
  EXPECT_NE(dom.find("<div id=\"status\">ready</div>"), std::string::npos) << dom.substr(0, 2000) << read_file(dir / "log.txt");
  EXPECT_EQ(dom.find("<div id=\"status\">error"), std::string::npos) << dom.substr(0, 2000);
  ASSERT_EQ(std::system((run + "--screenshot=" + (dir / "shot.png").string() + " " + page + " 2>> " + (dir / "log.txt").string()).c_str()), 0);
  cv::Mat img = cv::imread((dir / "shot.png").string());
  ASSERT_FALSE(img.empty()) << read_file(dir / "log.txt");
  int object = 0, other = 0;
  for (int y = 80; y < img.rows; ++y)  // below the control bar
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);  // BGR
      const int b = p[0], g = p[1], r = p[2];
      // The object's sand orange (230, 170, 90) under any lighting: green 0.62-0.9 of red, blue below 0.6 of it
      // (the thumb's orange, 255, 127, 14, has green at half of red).
      const bool orange = r > 100 && b < 0.6 * r && g > 0.62 * r && g < 0.9 * r;
      const bool background = std::abs(r - 244) < 12 && std::abs(g - 244) < 12 && std::abs(b - 244) < 12;
      object += orange;
      other += !orange && !background;
    }
  EXPECT_GT(object, 500) << "object pixels";
  EXPECT_GT(other, 500) << "hand pixels";
  fs::remove_all(dir);
}

}  // namespace
}  // namespace funco::eval
