#pragma once
// Glue for whole experiments: one scan = TR loop (orientation source) → k-space engine →
// in-memory reconstruction, with its per-TR log. Sees every library; holds no physics of its own.
#include <functional>
#include <optional>
#include <string>

#include "pmc/board/emulator.hpp"
#include "pmc/loop/closed_loop.hpp"
#include "pmc/loop/scan_log.hpp"
#include "pmc/phantoms/motion.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/recon/image.hpp"
#include "pmc/recon/kspace.hpp"
#include "pmc/seqsim/engine.hpp"

namespace pmc::experiments {

enum class Correction { kNone, kTruth, kTracker };
Correction parse_correction(const std::string& text);  // none | truth | tracker

struct ScanSpec {
  seqsim::Protocol protocol;
  phantoms::Trajectory motion;
  Correction correction = Correction::kTracker;
  board::Imperfections imperfections = board::Imperfections::kAll;
  // Applied to the device configuration after the imperfection profile (ablation, tests).
  std::function<void(board::DeviceConfig&)> tweak_device;
  loop::VirtualTrackerSettings tracker;
  // The tracker kind of a kTracker scan (docs/trackers.md); a pose kind takes `pose` (unset: the
  // kind's defaults for the seed).
  board::TrackerKind kind = board::TrackerKind::kVectorient;
  std::optional<board::PoseTrackerConfig> pose;
  int dof = 3;  // 6: FOV-shift correction too (truth, or a pose kind)
  seqsim::EngineOptions engine;
  std::uint64_t seed = 1;
  bool physics = true;  // false: run the TR loop only (the ablation needs no images)
  bool keep_kspace =
      true;  // false: drop the k-space once reconstructed (reproduce keeps only images)
  // A stable name of the scan ("fig9/mild/stationary"): non-empty, the engine returns noiseless
  // k-space and the scan adds its own draw, seqsim::noise_seed_for(seed, noise_role), so no two
  // roles share their noise. Empty: the engine's draw of `seed`, as a lone `pmcsim scan`.
  std::string noise_role;
  // With a role: this many more draws of the same noiseless k-space, seeds of noise_role + "#k"
  // (k = 1..n), reconstructed into ScanResult::noise_repeats, and the noiseless image into
  // ScanResult::noiseless (the noise floor, docs/reproduce.md).
  int noise_repeats = 0;
  // kTracker: the tracker's G becomes X·G·Xᵀ and its FOV shift X·Δ (loop/frame_source.hpp).
  std::optional<Eigen::Quaterniond> frame;
};

struct ScanResult {
  seqsim::ScanPlan plan;
  std::vector<loop::ScanLogRow> log;
  loop::ScanLogSummary summary;
  std::optional<tracker::ParserCounters> counters;  // tracker correction only
  seqsim::KSpace kspace;                            // empty unless physics
  recon::Image3 image;                              // empty unless physics
  phantoms::ScannerGeometry scanner;                // as used (tilts from the device profile)
  std::vector<recon::Image3> noise_repeats;         // ScanSpec::noise_repeats: other noise draws
  recon::Image3 noiseless;                          // with noise_repeats: the image without noise
};

// The device's configuration: the imperfection profile, then tweak_device.
board::DeviceConfig device_for(const ScanSpec& spec);

ScanResult run_scan(const ScanSpec& spec, const phantoms::Phantom& phantom);
// The two halves of run_scan: the TR loop (plan, log, summary; cheap) and the physics + recon.
ScanResult run_tr_loop(const ScanSpec& spec);
void run_physics(ScanResult& out, const ScanSpec& spec, const phantoms::Phantom& phantom,
                 seqsim::EngineStats* stats = nullptr);

// The physics of several scans of the same motion at once (seqsim::simulate_shared): each time
// node's fill and FFT serve all of them. The scans must have identical poses, scanner and engine
// options (specs[i] is scan i's; the engine options of specs[0] run); only their gradient
// rotations differ. Each gets its own noise (its spec's noise role).
void run_physics_shared(const std::vector<ScanResult*>& scans,
                        const std::vector<const ScanSpec*>& specs, const phantoms::Phantom& phantom,
                        seqsim::EngineStats* stats = nullptr);
// The engine's k-space of the scans, noiseless where the spec has a noise role (no recon).
void simulate_physics(const std::vector<ScanResult*>& scans, const ScanSpec& spec,
                      const phantoms::Phantom& phantom, seqsim::EngineStats* stats = nullptr);

// The noise stage and recon of a scan whose out.kspace is the engine's noiseless k-space (spec has
// a noise role): the repeats if asked for, then the scan's own draw into out.kspace, the image;
// the k-space is dropped unless spec.keep_kspace. Without a role: the recon only.
void finish_physics(ScanResult& out, const ScanSpec& spec);

// In-memory conversion of the engine's k-space to the reconstruction's, in the raw-file layout.
recon::KSpace to_recon_kspace(const seqsim::ScanPlan& plan, const seqsim::KSpace& ks);

// A trajectory that holds one pose (for the paper's stationary images at a given orientation).
phantoms::Trajectory held_pose(const phantoms::Trajectory& motion, double t_s);

}  // namespace pmc::experiments
