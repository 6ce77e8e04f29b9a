// `foresight info [--data DIR] [--json]`: what the Human3.6M archive holds and what the
// protocols make of it (evaluation.md sections 1, 5 and 6): frame counts per subject and action
// at 50 and 25 Hz, the missing files, the active (non-constant) feature dimensions of each
// representation on each protocol's training subjects, and the window counts per protocol and
// split. One subject is in memory at a time: per-subject feature moments are merged per protocol.
#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "commands.h"
#include "foresight/predictor/calibration.h"
#include "foresight/predictor/dataset.h"
#include "foresight/predictor/model_file.h"
#include "foresight/predictor/model_info.h"
#include "foresight/predictor/motion_io.h"

namespace foresight::cli {

namespace {

struct InfoCommandOptions {
  std::string data;   ///< dataset root ("" = $H36M_DIR, else the default)
  bool json = false;  ///< print JSON instead of text
  std::string model;  ///< describe this model file instead of the archive
};

constexpr Representation kRepresentations[] = {Representation::kExpmap, Representation::kQuaternion,
                                               Representation::kSixD};

struct SequenceCount {
  SequenceId id;
  int frames_50hz = 0;
  int frames_25hz = 0;
};

struct ProtocolSummary {
  Protocol protocol = Protocol::kP1;
  WindowOptions train_window;
  int train_sequences = 0;
  long train_frames_25hz = 0;
  long train_windows = 0;
  std::map<Representation, int> active_dims;
  std::vector<std::pair<std::string, int>> test_windows_per_subject;  ///< in split order
  int test_windows = 0;
  int test_stride = 0;
  std::vector<std::string> test_actions;
  std::vector<std::pair<std::string, std::string>> skipped_actions;
};

bool Contains(const std::vector<std::string>& list, const std::string& s) {
  return std::find(list.begin(), list.end(), s) != list.end();
}

std::string Join(const std::vector<std::string>& items, const char* sep) {
  std::string out;
  for (const std::string& s : items) out += (out.empty() ? "" : sep) + s;
  return out;
}

// `info --model FILE`: the model's configuration, size and provenance.
void RunModelInfo(const std::string& path, bool json) {
  const PredictorModel model = LoadPredictorModel(path);
  const GpConfig& c = model.params.config();
  const ModelProvenance& p = model.provenance;
  const nlohmann::json out = MakeModelInfoJson(model, path);
  if (json) {
    std::printf("%s\n", out.dump(2).c_str());
    return;
  }
  std::printf("model %s\n", path.c_str());
  std::printf(
      "  %d groups (%s), H = %d, F = %d, L = %d, M = %d, kernel %s, %s inducing inputs, noise "
      "%s%s\n",
      model.params.num_groups(), RepresentationToString(model.norm.representation).c_str(),
      c.input_size, c.output_size, c.num_latents, c.num_inducing,
      out["kernel"].get<std::string>().c_str(), c.shared_inducing ? "shared" : "per-latent",
      out["noise"].get<std::string>().c_str(),
      c.noise_rank > 0 ? (" (rank " + std::to_string(c.noise_rank) + ")").c_str() : "");
  std::printf("  parameters: %lld as GPyTorch counts them (%.3f M)\n",
              static_cast<long long>(model.params.CountGpytorchParameters()),
              model.params.CountGpytorchParameters() / 1e6);
  std::printf(
      "  trained on %s (%s, %zu files, %ld windows), %d epochs, best epoch %d, val nll %.5f\n",
      Join(p.training_subjects, " ").c_str(), p.protocol.c_str(), p.training_files.size(),
      p.num_training_windows, p.epochs, p.best_epoch, p.best_val_nll);
  std::printf("  validation: %s\n", p.validation.c_str());
  std::printf("  command: %s\n", p.command.c_str());
  if (model.root.has_value()) {
    const GpConfig& rc = model.root->params.config();
    std::string variance;
    if (model.root->noise_a.size() > 0) {
      variance = ", speed-dependent variance";
      const auto& edges = model.root->noise_bin_edges;
      if (!edges.empty()) {
        variance += " in " + std::to_string(edges.size() + 1) + " speed bins (edges";
        for (double e : edges) {
          char buf[32];
          std::snprintf(buf, sizeof buf, " %g", e);
          variance += buf;
        }
        variance += " m/s)";
      }
    }
    std::printf(
        "  root forecaster: learned (3 groups: forward, lateral, yaw; %d past poses, M = %d, "
        "L = %d%s)\n",
        model.root->num_past_poses, rc.num_inducing, rc.num_latents, variance.c_str());
  } else {
    std::printf("  root forecaster: none (the simulation uses constant velocity)\n");
  }
  const auto& cal = model.calibration;
  if (cal.empty()) {
    std::printf("  calibration: none\n");
  } else {
    auto at = [](const std::vector<double>& v, std::size_t k) { return k < v.size() ? v[k] : 1.0; };
    const std::size_t F = std::max(cal.feature_scale.size(), cal.position_scale.size());
    std::printf(
        "  calibration (%s): feature sd x %.2f / %.2f / %.2f, position sd x %.2f / %.2f / "
        "%.2f at steps 1 / %zu / %zu\n",
        cal.fitted_on.c_str(), at(cal.feature_scale, 0), at(cal.feature_scale, F / 2 - 1),
        at(cal.feature_scale, F - 1), at(cal.position_scale, 0), at(cal.position_scale, F / 2 - 1),
        at(cal.position_scale, F - 1), F / 2, F);
    for (const std::string& line : DescribeCalibrationDetails(cal)) {
      std::printf("    %s\n", line.c_str());
    }
  }
}

void RunInfoCommand(const InfoCommandOptions& options) {
  if (!options.model.empty()) {
    RunModelInfo(options.model, options.json);
    return;
  }
  const std::filesystem::path root = ResolveDataRoot(options.data);

  std::vector<SequenceCount> counts;
  std::vector<SequenceId> missing, excluded;
  ProtocolSummary p1, p2;
  p1.protocol = Protocol::kP1;
  p1.train_window = DefaultWindowOptions(Protocol::kP1);
  p2.protocol = Protocol::kP2;
  p2.train_window = DefaultWindowOptions(Protocol::kP2);
  std::map<Protocol, std::map<Representation, FeatureMoments>> moments;
  for (Protocol p : {Protocol::kP1, Protocol::kP2}) {
    for (Representation rep : kRepresentations) moments[p].emplace(rep, FeatureMoments(rep));
  }
  const WindowOptions p1_test_window{12, 50, 25, true};
  p1.test_stride = p1_test_window.stride;
  std::set<std::string> p1_test_actions;

  for (const std::string& subject : ArchiveSubjects()) {
    // Excluded sequences are loaded too, so that their frames are counted; then set aside.
    const std::vector<std::string> one = {subject};
    MotionSet set = LoadMotions(root, one, {.skip_excluded = false});
    missing.insert(missing.end(), set.missing.begin(), set.missing.end());
    for (int i = 0; i < set.num_sequences(); ++i) {
      counts.push_back({set.motions[i].id, set.file_num_frames[i], set.motions[i].num_frames()});
    }
    for (int i = set.num_sequences() - 1; i >= 0; --i) {
      if (IsExcludedSequence(set.motions[i].id)) {
        excluded.push_back(set.motions[i].id);
        set.motions.erase(set.motions.begin() + i);
        set.file_num_frames.erase(set.file_num_frames.begin() + i);
      }
    }
    // Each subject's moments are computed once and merged into every protocol it trains.
    std::map<Representation, FeatureMoments> subject_moments;
    for (ProtocolSummary* summary : {&p1, &p2}) {
      if (!Contains(TrainingSubjects(summary->protocol), subject)) continue;
      summary->train_sequences += set.num_sequences();
      summary->train_frames_25hz += set.num_frames();
      for (const Motion& m : set.motions) {
        summary->train_windows += CountWindows(m.num_frames(), summary->train_window);
      }
      for (Representation rep : kRepresentations) {
        auto it = subject_moments.find(rep);
        if (it == subject_moments.end()) {
          it = subject_moments.emplace(rep, FeatureMoments(rep)).first;
          it->second.AddMotions(set);
        }
        moments[summary->protocol].at(rep).Merge(it->second);
      }
    }
    if (Contains(TestSubjects(Protocol::kP1), subject)) {
      const TestWindowSelection sel = SelectP1TestWindows(set, p1_test_window);
      p1.test_windows_per_subject.emplace_back(subject, sel.num_windows());
      p1.test_windows += sel.num_windows();
      p1_test_actions.insert(sel.actions.begin(), sel.actions.end());
    }
    if (Contains(TestSubjects(Protocol::kP2), subject)) {
      const TestWindowSelection sel = SelectP2TestWindows(set);
      p2.test_windows_per_subject.emplace_back(subject, sel.num_windows());
      p2.test_windows = sel.num_windows();
      p2.test_actions = sel.actions;
      p2.skipped_actions = sel.skipped_actions;
    }
  }
  p1.test_actions.assign(p1_test_actions.begin(), p1_test_actions.end());
  for (const std::string& action : ArchiveActions()) {
    if (!p1_test_actions.count(action)) p1.skipped_actions.emplace_back(action, "no test window");
  }
  for (ProtocolSummary* summary : {&p1, &p2}) {
    for (auto& [rep, m] : moments[summary->protocol]) {
      summary->active_dims[rep] = m.count > 0 ? CalcFeatureNormalization(m).num_groups() : 0;
    }
  }

  const int num_expected = static_cast<int>(ArchiveSubjects().size() * ArchiveActions().size() * 2);
  if (options.json) {
    nlohmann::ordered_json j;
    j["data_root"] = root.string();
    j["num_files_expected"] = num_expected;
    j["num_files_present"] = counts.size();
    j["num_files_missing"] = missing.size();
    j["missing"] = nlohmann::ordered_json::array();
    for (const auto& id : missing) j["missing"].push_back(id.ToString());
    j["excluded"] = nlohmann::ordered_json::array();
    for (const auto& id : excluded) j["excluded"].push_back(id.ToString());
    nlohmann::ordered_json frames;
    for (const std::string& subject : ArchiveSubjects()) {
      nlohmann::ordered_json s = nlohmann::ordered_json::object();
      long total50 = 0, total25 = 0;
      for (const SequenceCount& c : counts) {
        if (c.id.subject != subject) continue;
        s[c.id.action + "_" + std::to_string(c.id.subaction)] = {{"frames_50hz", c.frames_50hz},
                                                                 {"frames_25hz", c.frames_25hz}};
        total50 += c.frames_50hz;
        total25 += c.frames_25hz;
      }
      s["total"] = {{"frames_50hz", total50}, {"frames_25hz", total25}};
      frames[subject] = s;
    }
    j["frames"] = frames;
    nlohmann::ordered_json protocols;
    for (const ProtocolSummary* p : {&p1, &p2}) {
      nlohmann::ordered_json q;
      q["training_subjects"] = TrainingSubjects(p->protocol);
      q["test_subjects"] = TestSubjects(p->protocol);
      q["num_input_frames"] = p->train_window.num_input_frames;
      q["num_output_frames"] = p->train_window.num_output_frames;
      nlohmann::ordered_json dims;
      for (Representation rep : kRepresentations) {
        dims[RepresentationToString(rep)] = p->active_dims.at(rep);
      }
      q["active_dims"] = dims;
      q["train_sequences"] = p->train_sequences;
      q["train_frames_25hz"] = p->train_frames_25hz;
      q["train_windows"] = p->train_windows;
      q["train_window_stride"] = p->train_window.stride;
      q["test_windows"] = p->test_windows;
      nlohmann::ordered_json per_subject = nlohmann::ordered_json::object();
      for (const auto& [subject, n] : p->test_windows_per_subject) per_subject[subject] = n;
      q["test_windows_per_subject"] = per_subject;
      if (p->protocol == Protocol::kP1) {
        q["test_window_stride"] = p->test_stride;
      } else {
        q["test_windows_per_action"] = 256;
      }
      q["test_actions"] = p->test_actions;
      q["num_test_actions"] = p->test_actions.size();
      nlohmann::ordered_json skipped = nlohmann::ordered_json::array();
      for (const auto& [action, reason] : p->skipped_actions) {
        skipped.push_back({{"action", action}, {"reason", reason}});
      }
      q["not_evaluated_actions"] = skipped;
      protocols[ProtocolToString(p->protocol)] = q;
    }
    j["protocols"] = protocols;
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }

  std::printf("Human3.6M exp-map archive at %s\n", root.c_str());
  std::printf("  %zu of %d files present, %zu missing, %zu excluded by every protocol (%s)\n",
              counts.size(), num_expected, missing.size(), excluded.size(),
              excluded.empty() ? "-" : excluded[0].ToString().c_str());
  std::vector<std::string> missing_names;
  for (const auto& id : missing) missing_names.push_back(id.ToString());
  std::printf("  missing: %s\n\n",
              missing_names.empty() ? "none" : Join(missing_names, " ").c_str());
  std::printf("Frames per file, 50 Hz / 25 Hz (- = missing):\n");
  std::printf("  %-4s %-16s %13s %13s\n", "", "action", "subaction 1", "subaction 2");
  for (const std::string& subject : ArchiveSubjects()) {
    long total50 = 0, total25 = 0;
    for (const std::string& action : ArchiveActions()) {
      std::string cells[2] = {"-", "-"};
      for (const SequenceCount& c : counts) {
        if (c.id.subject == subject && c.id.action == action) {
          cells[c.id.subaction - 1] =
              std::to_string(c.frames_50hz) + " / " + std::to_string(c.frames_25hz);
          total50 += c.frames_50hz;
          total25 += c.frames_25hz;
        }
      }
      std::printf("  %-4s %-16s %13s %13s\n", subject.c_str(), action.c_str(), cells[0].c_str(),
                  cells[1].c_str());
    }
    std::printf("  %-4s %-16s %13s\n", subject.c_str(), "(total)",
                (std::to_string(total50) + " / " + std::to_string(total25)).c_str());
  }
  for (const ProtocolSummary* p : {&p1, &p2}) {
    std::printf("\nProtocol %s: train %s, test %s (25 Hz, H %d, F %d)\n",
                ProtocolToString(p->protocol).c_str(),
                Join(TrainingSubjects(p->protocol), " ").c_str(),
                Join(TestSubjects(p->protocol), " ").c_str(), p->train_window.num_input_frames,
                p->train_window.num_output_frames);
    std::printf("  active dims (std > 1e-4 over %ld training frames):", p->train_frames_25hz);
    for (Representation rep : kRepresentations) {
      std::printf(" %s %d", RepresentationToString(rep).c_str(), p->active_dims.at(rep));
    }
    std::printf("\n  training windows (stride 1, %d sequences): %ld\n", p->train_sequences,
                p->train_windows);
    std::string per_subject;
    for (const auto& [subject, n] : p->test_windows_per_subject) {
      per_subject += (per_subject.empty() ? "" : ", ") + subject + " " + std::to_string(n);
    }
    if (p->protocol == Protocol::kP1) {
      std::printf("  test windows (stride %d): %d (%s) over %zu actions\n", p->test_stride,
                  p->test_windows, per_subject.c_str(), p->test_actions.size());
    } else {
      std::printf("  test windows (256 per action): %d over %zu actions\n", p->test_windows,
                  p->test_actions.size());
    }
    for (const auto& [action, reason] : p->skipped_actions) {
      std::printf("  not evaluated: %s (%s)\n", action.c_str(), reason.c_str());
    }
  }
}

}  // namespace

void SetupInfoCommand(CLI::App& app) {
  auto options = std::make_shared<InfoCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "info",
      "Describe the Human3.6M archive: frame counts per subject and action (50 and 25 Hz), "
      "missing files, active feature dimensions per representation, and window counts per "
      "protocol and split");
  cmd->add_option("--data", options->data,
                  "Dataset root holding dataset/S<k>/<action>_<n>.txt[.gz] (default: $H36M_DIR, "
                  "else ../shared/data/h3.6m)");
  cmd->add_flag("--json", options->json, "Print the numbers as JSON");
  cmd->add_option("--model", options->model,
                  "Describe this model file instead (configuration, parameter count, provenance)")
      ->check(CLI::ExistingFile);
  cmd->footer(
      "Exit codes: 0 success, 2 bad input (missing folder, bad archive file: the message names "
      "the file and line).");
  cmd->callback([options]() { RunInfoCommand(*options); });
}

}  // namespace foresight::cli
