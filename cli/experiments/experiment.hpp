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
  seqsim::EngineOptions engine;
  std::uint64_t seed = 1;
  bool physics = true;  // false: run the TR loop only (the ablation needs no images)
  bool keep_kspace =
      true;  // false: drop the k-space once reconstructed (reproduce keeps only images)
};

struct ScanResult {
  seqsim::ScanPlan plan;
  std::vector<loop::ScanLogRow> log;
  loop::ScanLogSummary summary;
  std::optional<tracker::ParserCounters> counters;  // tracker correction only
  seqsim::KSpace kspace;                            // empty unless physics
  recon::Image3 image;                              // empty unless physics
  phantoms::ScannerGeometry scanner;                // as used (tilts from the device profile)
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
// options (spec is any one of their specs); only their gradient rotations differ.
void run_physics_shared(const std::vector<ScanResult*>& scans, const ScanSpec& spec,
                        const phantoms::Phantom& phantom, seqsim::EngineStats* stats = nullptr);

// In-memory conversion of the engine's k-space to the reconstruction's, in the raw-file layout.
recon::KSpace to_recon_kspace(const seqsim::ScanPlan& plan, const seqsim::KSpace& ks);

// A trajectory that holds one pose (for the paper's stationary images at a given orientation).
phantoms::Trajectory held_pose(const phantoms::Trajectory& motion, double t_s);

}  // namespace pmc::experiments
