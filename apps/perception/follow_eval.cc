// follow_eval: OTB metrics (success curve and AUC over IoU thresholds, precision at 20 px, FPS)
// of follow_track output against ground truth, for one sequence or a folder of sequences.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "pantilt/perception/otb_metrics.h"
#include "cli_common.h"

namespace {

namespace fs = std::filesystem;
using namespace pantilt::perception;

// Boxes of follow_track's boxes.csv (header frame,x,y,w,h,score,state). A row whose state is
// `failed` or `detecting` is no box (a miss): the robot gets none then either.
std::vector<cv::Rect2d> ReadPredictions(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open predictions '" + path.string() + "'");
  std::vector<cv::Rect2d> boxes;
  std::string line;
  std::getline(in, line);  // header
  int number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty()) continue;
    const std::string where = path.string() + ":" + std::to_string(number) + ": ";
    std::istringstream row(line);
    std::string field;
    std::vector<double> v;
    for (int i = 0; i < 5 && std::getline(row, field, ','); ++i) {
      std::size_t used = 0;
      double value = 0.0;
      try {
        value = std::stod(field, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != field.size()) {
        throw std::runtime_error(where + "field " + std::to_string(i + 1) + " is not a number: '" +
                                 field + "'");
      }
      v.push_back(value);
    }
    if (v.size() < 5) throw std::runtime_error(where + "expected frame,x,y,w,h,...");
    std::string score, state;
    std::getline(row, score, ',');
    std::getline(row, state, ',');
    if (state == "failed" || state == "detecting") {
      boxes.emplace_back();
    } else {
      boxes.emplace_back(v[1], v[2], v[3], v[4]);
    }
  }
  return boxes;
}

double ReadFps(const fs::path& pred) {
  const fs::path summary = pred.parent_path() / "summary.json";
  if (!fs::exists(summary)) return 0.0;
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(summary));
  // null: nothing was tracked, so there is no rate.
  return j.contains("fps") && j["fps"].is_number() ? j["fps"].get<double>() : 0.0;
}

fs::path FindGroundTruth(const fs::path& dir) {
  for (const char* name : {"groundtruth_rect.txt", "groundtruth.txt"}) {
    if (fs::exists(dir / name)) return dir / name;
  }
  return {};
}

void Print(const std::string& name, const OtbMetrics& m, double fps) {
  std::printf("%-24s frames %5d  AUC %.3f  P@20px %.3f  FPS %6.1f\n", name.c_str(), m.frames, m.auc,
              m.precision_20px, fps);
}

}  // namespace

int main(int argc, char** argv) {
  std::string pred, gt, curve_csv;
  CLI::App app{"OTB success/precision metrics for follow_track output"};
  pantilt::apps::StandardFlags(app);
  app.add_option("--pred", pred, "boxes.csv, or a folder holding SEQ/boxes.csv")->required();
  app.add_option("--gt", gt, "groundtruth.txt, or a folder holding SEQ/groundtruth(_rect).txt")
      ->required();
  app.add_option("--curve", curve_csv, "write the overall success curve (threshold,success) here (default: none)");
  CLI11_PARSE(app, argc, argv);
  try {
    // Checked (and its folder made) before any work; written whole and renamed at the end.
    std::optional<pantilt::apps::StagedFile> curve;
    if (!curve_csv.empty()) curve.emplace(curve_csv, "--curve");
    std::vector<OtbMetrics> all;
    double fps_sum = 0.0;
    int fps_count = 0;
    auto one = [&](const std::string& name, const fs::path& p, const fs::path& g) {
      std::vector<cv::Rect2d> predicted = ReadPredictions(p);
      const std::vector<cv::Rect2d> truth = ReadBoxFile(g.string());
      // Trackers that stopped early miss the remaining frames.
      predicted.resize(truth.size(), cv::Rect2d());
      const OtbMetrics m = EvaluateOtb(predicted, truth);
      const double fps = ReadFps(p);
      if (fps > 0) {
        fps_sum += fps;
        ++fps_count;
      }
      Print(name, m, fps);
      all.push_back(m);
    };
    if (fs::is_directory(gt)) {
      for (const auto& e : fs::directory_iterator(gt)) {
        if (!e.is_directory()) continue;
        const fs::path g = FindGroundTruth(e.path());
        const fs::path p = fs::path(pred) / e.path().filename() / "boxes.csv";
        if (g.empty() || !fs::exists(p)) continue;
        one(e.path().filename().string(), p, g);
      }
      if (all.empty()) throw std::runtime_error("no sequence with both ground truth and boxes.csv");
    } else {
      one(fs::path(pred).parent_path().filename().string(), pred, gt);
    }
    const OtbMetrics total = CombineOtb(all);
    Print("ALL", total, fps_count > 0 ? fps_sum / fps_count : 0.0);
    if (!curve_csv.empty()) {
      std::ostringstream out;
      out << "threshold,success\n";
      for (std::size_t i = 0; i < total.thresholds.size(); ++i) {
        out << total.thresholds[i] << ',' << total.success[i] << '\n';
      }
      std::ofstream file(curve->Path());
      file << out.str();
      if (!file.flush()) throw std::runtime_error("cannot write " + curve_csv);
      file.close();
      curve->Commit();
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "follow_eval: " << e.what() << "\n";
    return 1;
  }
}
