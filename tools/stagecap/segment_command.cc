// stagecap segment --session DIR --poses gt [--pose-noise DEG] --out DIR [--method
// full|rgb|noprior|grabcut] stagecap eval-seg --session DIR --labels DIR [--json FILE]
#include <chrono>
#include <fstream>
#include <random>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "body/actor.h"
#include "io/session.h"
#include "segmentation/pose_prior.h"
#include "segmentation/segmenter.h"
#include "sim/simulator.h"
#include "tools/stagecap/commands.h"
#include "tracking/skeleton_fit.h"

namespace stagecap::cli {
namespace {

struct SegmentArgs {
  std::string session, poses = "gt", out, method = "full", actor;
  double pose_noise_deg = 0;
  double noise_tau_s = 0.2;
  double prior_sigma_deg = 0;  // 0: from the pose noise
  double smoothness = -1;      // < 0: SegmenterOptions' default
  int background_components = SegmenterOptions{}.background_components;
  double solve_scale = 1.0;
  int working_pixels = SegmenterOptions{}.working_pixels;
  double feature_blur_sigma_px = SegmenterOptions{}.feature_blur_sigma_px;
  std::string prior_renderer = "mesh";
  double prior_scale = PosePriorOptions{}.resolution_scale;
  bool prior_scale_given = false;
  int prior_samples = PosePriorOptions{}.samples;
  bool prior_antithetic = PosePriorOptions{}.antithetic;
  int cut_sweeps = GraphCutOptions{}.max_cycles;
  int cut_levels = SegmenterOptions{}.graph_cut.coarse_levels;
  int cut_band_px = SegmenterOptions{}.graph_cut.band_px;
  bool fixed_models = false;
  std::uint64_t seed = 1;
  int overlays = 3;
};

void RunSegment(const SegmentArgs& a) {
  if (a.method != "full" && a.method != "rgb" && a.method != "noprior" && a.method != "grabcut" &&
      a.method != "prior") {
    throw std::runtime_error("--method: expected full, rgb, noprior, grabcut or prior, got '" +
                             a.method + "'");
  }
  SessionReader session(a.session);
  const std::filesystem::path dir(a.session);
  const Actor actor =
      LoadActor(a.actor.empty() ? dir / "actor/actor.yaml" : std::filesystem::path(a.actor));
  std::vector<Eigen::VectorXd> dofs;
  if (a.poses == "gt") {
    dofs = ReadGroundTruthDofs(dir, session.num_frames());
  } else {
    // A pose file with 3D joints (SPEC.md): the actor's skeleton fitted per frame.
    double rms = 0;
    dofs = FitSkeletonToPoseSequence(actor.skeleton, ReadPoseFile(a.poses), session.num_frames(),
                                     {}, &rms);
    fmt::print("{}: skeleton fitted to {} frames, median joint RMS {:.1f} mm\n", a.poses,
               dofs.size(), 1000 * rms);
  }
  const int L = actor.MaxLabel() + 1;
  const Skeleton& sk = actor.skeleton;
  const int nc = static_cast<int>(session.cameras().size());
  const std::int64_t frames = session.num_frames();
  std::filesystem::create_directories(std::filesystem::path(a.out) / "labels");
  std::filesystem::create_directories(std::filesystem::path(a.out) / "overlays");
  // Noisy "tracked" poses and their constant-velocity predictions.
  std::mt19937_64 rng(a.seed);
  std::normal_distribution<double> n01(0, 1);
  // A tracker's error is correlated in time (it follows the same wrong
  // local optimum for a while): per DOF a stationary AR(1) process with the
  // given std and correlation rho = exp(-dt / tau); tau = 0 is white noise.
  const double rho = a.noise_tau_s > 0 ? std::exp(-1.0 / (session.info().fps * a.noise_tau_s)) : 0;
  std::vector<Eigen::VectorXd> noisy(frames);
  Eigen::VectorXd error = Eigen::VectorXd::Zero(sk.num_dofs());
  for (std::int64_t f = 0; f < frames; ++f) {
    for (int d = 0; d < sk.num_dofs(); ++d) {
      const bool rot = sk.dofs()[d].type == DofType::kRotation;
      const double sigma = rot ? a.pose_noise_deg * M_PI / 180 : 0.01 * a.pose_noise_deg;
      error(d) =
          f == 0 ? sigma * n01(rng) : rho * error(d) + std::sqrt(1 - rho * rho) * sigma * n01(rng);
    }
    noisy[f] = dofs[f] + error;
  }
  // What the perturbation means in space: the mean distance of the canonical
  // joints of the constant-velocity predictions (what the prior is centred
  // on) from the poses the prior should find; to compare with a tracker's.
  if (a.pose_noise_deg > 0 && frames > 2) {
    double sum = 0;
    std::int64_t n = 0;
    for (std::int64_t f = 2; f < frames; ++f) {
      const auto truth = sk.CanonicalPositions(sk.ForwardKinematics(dofs[f]));
      const auto predicted =
          sk.CanonicalPositions(sk.ForwardKinematics(PredictPose(noisy[f - 1], noisy[f - 2])));
      for (int j = 0; j < kNumCanonicalJoints; ++j, ++n) sum += (predicted[j] - truth[j]).norm();
    }
    fmt::print("pose noise {} deg (tau {} s): mean joint error of the predicted poses {:.2f} cm\n",
               a.pose_noise_deg, a.noise_tau_s, 100 * sum / n);
  }
  SegmenterOptions so;
  so.rgb_features = a.method == "rgb";
  so.use_prior = a.method != "noprior";
  // No prior (or --fixed-models): the models from the first frame, kept.
  so.refit_models = a.method != "noprior" && !a.fixed_models;
  if (a.smoothness >= 0) so.smoothness = a.smoothness;
  so.graph_cut.max_cycles = a.cut_sweeps;
  so.graph_cut.coarse_levels = a.cut_levels;
  so.graph_cut.band_px = a.cut_band_px;
  so.background_components = a.background_components;
  so.solve_scale = a.solve_scale;
  so.working_pixels = a.working_pixels;
  so.feature_blur_sigma_px = a.feature_blur_sigma_px;
  PosePriorOptions po;
  po.seed = a.seed;
  // The prior's spread follows the expected prediction error: a
  // constant-velocity prediction 2 p1 - p2 from poses whose errors have std e
  // and correlation rho between frames has error std sqrt(5 - 4 rho) e per DOF
  // (sqrt(5) e for white noise).
  // The prior is drawn a little narrower than that error (kPriorShare):
  // on harsh with 1 deg noise (prediction std 1.27 deg) mean material IoU
  // per phase was 0.739/0.663/0.783/0.754 at 2 deg, 0.762/0.708/0.802/0.774
  // at 1.3, 0.771/0.718/0.812/0.782 at 1.0 and 0.773/0.725/0.814/0.787 at
  // 0.7; stage_lights 0.896-0.905 at 2, 0.899-0.912 at 1.0. A wide prior
  // blurs the thin parts (hands, shoes) below the background's share.
  constexpr double kPriorShare = 0.8, kMinPriorSigmaDeg = 0.5;
  const double gain = std::sqrt(5 - 4 * rho);
  po.rotation_sigma_deg = std::max(kMinPriorSigmaDeg, kPriorShare * gain * a.pose_noise_deg);
  // Translations (the noise adds 1 cm per degree): at least 2 cm; 1 cm
  // measured worse on stage_lights (0.889-0.909 against 0.898-0.917).
  po.translation_sigma_m = std::max(0.02, kPriorShare * gain * 0.01 * a.pose_noise_deg);
  if (a.prior_sigma_deg > 0) po.rotation_sigma_deg = a.prior_sigma_deg;
  po.resolution_scale = a.prior_scale;
  po.samples = a.prior_samples;
  po.antithetic = a.prior_antithetic;
  if (a.prior_scale_given) po.max_render_pixels = 0;  // the scale asked for, whatever the size
  if (a.prior_renderer == "mesh") {
    po.renderer = PriorRenderer::kMesh;
  } else if (a.prior_renderer == "sog") {
    po.renderer = PriorRenderer::kSogSplat;
  } else {
    throw std::runtime_error("--prior-renderer: expected mesh or sog, got '" + a.prior_renderer +
                             "'");
  }
  po.motion_gain =
      a.pose_noise_deg > 0 ? 0.0 : po.motion_gain;  // the noisy velocity would double count
  std::ofstream quality(std::filesystem::path(a.out) / "quality.csv", std::ios::trunc);
  quality << "camera,frame,prior_iou,energy_per_pixel,max_area_change,ms\n";
  double total_ms = 0, ms_prior = 0, ms_features = 0, ms_appearance = 0, ms_cut = 0;
  for (int c = 0; c < nc; ++c) {
    const Camera& cam = session.cameras()[c];
    cv::VideoWriter writer((std::filesystem::path(a.out) / "labels" / (cam.name + ".mkv")).string(),
                           cv::CAP_FFMPEG, cv::VideoWriter::fourcc('H', 'F', 'Y', 'U'),
                           session.info().fps, cv::Size(cam.width, cam.height), true);
    if (!writer.isOpened()) throw std::runtime_error("cannot write label video for " + cam.name);
    MaterialSegmenter segmenter(L, so);
    for (std::int64_t f = 0; f < frames; ++f) {
      const Eigen::VectorXd& p1 = noisy[std::max<std::int64_t>(0, f - 1)];
      const Eigen::VectorXd& p2 = noisy[std::max<std::int64_t>(0, f - 2)];
      const Eigen::VectorXd predicted = f >= 2 ? PredictPose(p1, p2) : noisy[f];
      const auto t0 = std::chrono::steady_clock::now();
      const auto prior =
          ComputePosePrior(actor, predicted, p1 - p2, cam, L, po, static_cast<std::uint64_t>(f));
      const double prior_ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      const cv::Mat image = session.ReadFrame(c, f);
      cv::Mat labels;
      double ms = prior_ms;
      if (a.method == "prior") {
        // The pose prior alone: what the appearance and smoothness add.
        const auto t1 = std::chrono::steady_clock::now();
        labels = MostLikelyLabels(prior);
        ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1)
                  .count();
        quality << fmt::format("{},{},,,,{:.3f}\n", cam.name, f, ms);
      } else if (a.method == "grabcut") {
        const auto t1 = std::chrono::steady_clock::now();
        const cv::Rect box = PriorRegionOfInterest(prior, 12);
        cv::Mat mask, bgd, fgd;
        if (box.area() > 0) {
          cv::grabCut(image, mask, box, bgd, fgd, 3, cv::GC_INIT_WITH_RECT);
          labels = (mask == cv::GC_FGD) | (mask == cv::GC_PR_FGD);
          labels.setTo(1, labels);  // foreground only: grabCut has no materials
        } else {
          labels = cv::Mat::zeros(image.size(), CV_8U);
        }
        ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1)
                  .count();
        quality << fmt::format("{},{},,,,{:.3f}\n", cam.name, f, ms);
      } else {
        const SegmentationResult r = segmenter.Segment(image, prior);
        labels = r.labels;
        ms += r.ms_features + r.ms_appearance + r.ms_graph_cut;
        ms_features += r.ms_features;
        ms_appearance += r.ms_appearance;
        ms_cut += r.ms_graph_cut;
        double max_change = 0;
        for (double ch : r.quality.area_change) max_change = std::max(max_change, ch);
        quality << fmt::format("{},{},{:.4f},{:.4f},{:.4f},{:.3f}\n", cam.name, f,
                               r.quality.prior_iou, r.quality.energy_per_pixel, max_change, ms);
      }
      ms_prior += prior_ms;
      total_ms += ms;
      cv::Mat bgr;
      cv::cvtColor(labels, bgr, cv::COLOR_GRAY2BGR);
      writer.write(bgr);
      if (a.overlays > 0 && (f == frames / 6 || f == frames / 2 || f == 5 * frames / 6)) {
        // Left: the labels over the image; right: the prior's most likely
        // label (what the pose predicted), so prior errors and segmentation
        // errors can be told apart.
        const cv::Mat most_likely = MostLikelyLabels(prior);
        cv::Mat left, right, overlay;
        cv::addWeighted(image, 0.5, ColorizeLabels(labels), 0.5, 0, left);
        cv::addWeighted(image, 0.5, ColorizeLabels(most_likely), 0.5, 0, right);
        cv::putText(left, "labels", {8, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.7, {255, 255, 255}, 2);
        cv::putText(right, "prior (most likely)", {8, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.7,
                    {255, 255, 255}, 2);
        cv::hconcat(left, right, overlay);
        cv::imwrite(
            (std::filesystem::path(a.out) / "overlays" / fmt::format("{}_{:05d}.png", cam.name, f))
                .string(),
            overlay);
      }
    }
    fmt::print(stderr, "\r{} segmented ({}/{})", cam.name, c + 1, nc);
  }
  const double views = static_cast<double>(nc * frames);
  fmt::print(stderr, "\n");
  fmt::print(
      "{} x {} views segmented ({}), {:.2f} ms per view: prior {:.2f}, features {:.2f}, appearance "
      "{:.2f}, "
      "graph cut {:.2f} -> {}\n",
      nc, frames, a.method, total_ms / views, ms_prior / views, ms_features / views,
      ms_appearance / views, ms_cut / views, a.out);
}

struct EvalSegArgs {
  std::string session, labels, json;
};

void RunEvalSeg(const EvalSegArgs& a) {
  SessionReader session(a.session);
  if (!session.has_labels()) throw std::runtime_error(a.session + ": no gt/labels to compare with");
  std::vector<double> keys;
  const auto it = session.info().provenance.find("lighting_keyframes_s");
  if (it != session.info().provenance.end() && !it->second.empty()) {
    std::stringstream ss(it->second);
    std::string t;
    while (std::getline(ss, t, ',')) keys.push_back(std::stod(t));
  }
  auto phase_of = [&](std::int64_t f) {
    const double t = f / session.info().fps;
    int p = 0;
    for (size_t k = 1; k < keys.size(); ++k) {
      if (t >= keys[k]) p = static_cast<int>(k);
    }
    return p;
  };
  const int phases = std::max<int>(1, static_cast<int>(keys.size()));
  // One more slot: the frames right after each lighting change (within
  // kAfterChangeS of a key time > 0), where models fitted before the change
  // are most wrong.
  constexpr double kAfterChangeS = 0.25;
  const int after_change = phases;
  auto is_after_change = [&](std::int64_t f) {
    const double t = f / session.info().fps;
    for (size_t k = 1; k < keys.size(); ++k) {
      if (t >= keys[k] && t < keys[k] + kAfterChangeS) return true;
    }
    return false;
  };
  const int L = 6;
  // [slot][label]: intersection and union summed over views; foreground separately.
  std::vector<std::vector<double>> inter(phases + 1, std::vector<double>(L, 0)),
      uni(phases + 1, std::vector<double>(L, 0));
  std::vector<double> fg_i(phases + 1, 0), fg_u(phases + 1, 0);
  // confusion[gt][ours] in pixels, all phases.
  std::vector<std::vector<double>> confusion(L, std::vector<double>(L, 0));
  for (int c = 0; c < static_cast<int>(session.cameras().size()); ++c) {
    const std::filesystem::path video =
        std::filesystem::path(a.labels) / "labels" / (session.cameras()[c].name + ".mkv");
    cv::VideoCapture cap(video.string(), cv::CAP_FFMPEG);
    if (!cap.isOpened()) throw std::runtime_error(video.string() + ": cannot open");
    for (std::int64_t f = 0; f < session.num_frames(); ++f) {
      cv::Mat bgr, ours;
      if (!cap.read(bgr))
        throw std::runtime_error(fmt::format("{}: frame {} missing", video.string(), f));
      cv::extractChannel(bgr, ours, 0);
      const cv::Mat gt = session.ReadLabels(c, f);
      std::vector<int> slots = {phase_of(f)};
      if (is_after_change(f)) slots.push_back(after_change);
      for (int l = 1; l < L; ++l) {
        const double i = cv::countNonZero((ours == l) & (gt == l)),
                     u = cv::countNonZero((ours == l) | (gt == l));
        for (int p : slots) {
          inter[p][l] += i;
          uni[p][l] += u;
        }
      }
      for (int g = 0; g < L; ++g) {
        const cv::Mat is_g = gt == g;
        for (int l = 0; l < L; ++l) {
          if (g == 0 && l == 0) continue;
          confusion[g][l] += cv::countNonZero(is_g & (ours == l));
        }
      }
      const double fi = cv::countNonZero((ours > 0) & (gt > 0)),
                   fu = cv::countNonZero((ours > 0) | (gt > 0));
      for (int p : slots) {
        fg_i[p] += fi;
        fg_u[p] += fu;
      }
    }
  }
  static const char* kNames[] = {"background", "skin", "hair", "shirt", "trousers", "shoes"};
  nlohmann::json report;
  report["session"] = a.session;
  report["labels"] = a.labels;
  fmt::print("{:<10} {:>12} {:>8} {:>8} {:>8} {:>8} {:>8} {:>10} {:>8}\n", "phase", "from_s",
             "skin", "hair", "shirt", "trousers", "shoes", "materials", "fg");
  for (int p = 0; p <= phases; ++p) {
    if (fg_u[p] == 0) continue;  // a key after the end of the session; no change
    double sum = 0;
    int n = 0;
    nlohmann::json j;
    std::string row =
        p == after_change
            ? fmt::format("{:<10} {:>12}", "changes", fmt::format("+{:.2f}", kAfterChangeS))
            : fmt::format("{:<10} {:>12.2f}", p, keys.empty() ? 0.0 : keys[p]);
    for (int l = 1; l < L; ++l) {
      const double iou = uni[p][l] > 0 ? inter[p][l] / uni[p][l] : 0;
      if (uni[p][l] > 0) {
        sum += iou;
        ++n;
      }
      j[kNames[l]] = iou;
      row += fmt::format(" {:>8.3f}", iou);
    }
    const double fg = fg_u[p] > 0 ? fg_i[p] / fg_u[p] : 0;
    j["materials_mean"] = n ? sum / n : 0;
    j["foreground"] = fg;
    if (p == after_change) {
      j["within_s"] = kAfterChangeS;
      report["after_changes"] = j;
    } else {
      report["phases"].push_back(j);
    }
    fmt::print("{} {:>10.3f} {:>8.3f}\n", row, n ? sum / n : 0, fg);
  }
  fmt::print("confusion (rows: truth, columns: ours, share of the truth's pixels):\n{:<10}", "");
  for (int l = 0; l < L; ++l) fmt::print(" {:>10}", kNames[l]);
  fmt::print("\n");
  for (int g = 1; g < L; ++g) {
    double total = 0;
    for (int l = 0; l < L; ++l) total += confusion[g][l];
    fmt::print("{:<10}", kNames[g]);
    for (int l = 0; l < L; ++l) {
      fmt::print(" {:>10.3f}", total > 0 ? confusion[g][l] / total : 0.0);
      report["confusion"][kNames[g]][kNames[l]] = confusion[g][l];
    }
    fmt::print("\n");
  }
  if (!a.json.empty()) {
    std::ofstream(a.json) << report.dump(2) << "\n";
    fmt::print("wrote {}\n", a.json);
  }
}

}  // namespace

void RegisterSegmentCommands(CLI::App& app) {
  auto s = std::make_shared<SegmentArgs>();
  CLI::App* seg = app.add_subcommand(
      "segment", "Material segmentation of every view of a session (label videos, overlays)");
  seg->add_option("--session", s->session, "session directory")->required();
  seg->add_option("--poses", s->poses,
                  "pose source for the prior: gt (the session's gt/dofs.jsonl) or a pose file "
                  "with 3D joints (SPEC.md JSONL; the actor's skeleton is fitted per frame)")
      ->capture_default_str();
  seg->add_option(
      "--pose-noise", s->pose_noise_deg,
      "std of the pose error added to every DOF, degrees (1 cm per degree for translations)");
  seg->add_option("--noise-tau", s->noise_tau_s,
                  "correlation time of the pose error, seconds (0 = independent per frame)")
      ->capture_default_str();
  seg->add_option("--prior-sigma", s->prior_sigma_deg,
                  "per-DOF std of the prior's pose samples, degrees (default: max(0.5, 0.8 x "
                  "the expected prediction error))");
  seg->add_option("--smoothness", s->smoothness, "lambda of the Potts term (default 12)");
  seg->add_option("--background-components", s->background_components,
                  "Gaussians in the background model (1 = a single model)")
      ->capture_default_str();
  seg->add_option("--solve-scale", s->solve_scale, "solve at this fraction of the resolution")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 1.0));
  seg->add_option("--working-pixels", s->working_pixels,
                  "images above this many pixels are segmented at the scale that brings them to "
                  "it (0 = full resolution)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  seg->add_option("--actor", s->actor, "actor file (default: the session's actor/actor.yaml)");
  seg->add_option("--feature-blur", s->feature_blur_sigma_px,
                  "Gaussian blur (sigma, px) of the image before the colour features")
      ->capture_default_str();
  seg->add_option("--prior-scale", s->prior_scale,
                  "resolution of the prior's label maps, fraction of the image's (default: a "
                  "quarter, at most 160 x 120 pixels)")
      ->check(CLI::Range(0.05, 1.0))
      ->each([s](const std::string&) { s->prior_scale_given = true; });
  seg->add_option("--prior-samples", s->prior_samples, "poses drawn for the prior's label maps")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  seg->add_option("--prior-antithetic", s->prior_antithetic,
                  "the prior's poses in mirrored pairs about the predicted pose (true/false)")
      ->capture_default_str();
  seg->add_option("--cut-sweeps", s->cut_sweeps, "alpha-expansion sweeps of the graph cut")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  seg->add_option("--cut-levels", s->cut_levels,
                  "coarse levels of the graph cut (0 = solve every pixel at full resolution)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  seg->add_option("--cut-band", s->cut_band_px,
                  "graph cut with coarse levels: half-width of the band solved at full "
                  "resolution around the coarse boundaries (px)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  seg->add_option("--prior-renderer", s->prior_renderer,
                  "label maps of the prior's samples: mesh (the actor's reduced mesh) or sog "
                  "(splatted SoG, faster, blobby)")
      ->capture_default_str();
  seg->add_flag("--fixed-models", s->fixed_models,
                "fit the appearance models on the first frame and keep them (no re-estimation): "
                "what the features' lighting invariance alone buys");
  seg->add_option("--method", s->method,
                  "full | rgb (RGB appearance) | noprior | grabcut | prior (the pose prior's most "
                  "likely labels)")
      ->capture_default_str();
  seg->add_option("--out", s->out, "output folder (labels/<cam>.mkv, overlays/, quality.csv)")
      ->required();
  seg->add_option("--seed", s->seed, "random seed")->capture_default_str();
  seg->callback([s] { RunSegment(*s); });
  auto e = std::make_shared<EvalSegArgs>();
  CLI::App* ev = app.add_subcommand(
      "eval-seg", "Per-material and foreground IoU of a segmentation against gt/labels");
  ev->add_option("--session", e->session, "session directory")->required();
  ev->add_option("--labels", e->labels, "output folder of `stagecap segment`")->required();
  ev->add_option("--json", e->json, "write the report as JSON");
  ev->callback([e] { RunEvalSeg(*e); });
}

}  // namespace stagecap::cli
