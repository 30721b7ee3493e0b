#pragma once
// Reuse of the engine's raster stage across scans (docs/engine.md, "Object cache"). A scan's fine
// object (phantom raster, label map, dipole maps, active list) and its receive-field table depend
// on the phantom, the fine grid, the raster options, the steady-state tissue values and the coils —
// not on the motion, the gradient rotations or the noise. Scans that agree in all of those (e.g.
// reproduce's scans on one common grid) can share them: an ObjectCache passed through
// EngineResources::object_cache holds the most recent one, and a scan whose inputs are equal, byte
// for byte, reuses it. The k-space is bit-identical to building it afresh; only the per-scan centre
// frequency (the mean object field at the scan's first pose) is computed per scan.
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include "pmc/seqsim/fine_object.hpp"

namespace pmc::seqsim {

// What the raster stage builds for a scan, shared read-only between the scans that reuse it.
struct SharedObject {
  std::shared_ptr<const FineObject> object;
  std::shared_ptr<const detail::CoilMaps>
      coil_table;  // null when VoxelPhysics evaluates coils exactly
};

// The raster stage's inputs, as bytes (equal bytes: equal build). Covers the phantom by value
// (tissues, primitives, flags; its PD texture — a function — by its type and its values at 729
// fixed points in the phantom's bounds), the grid (n, spacing, origin, direction), supersample, the
// tissue values steady_state_values(phantom, protocol) (TR, TE, flip and T1/T2*/PD, as the raster
// sees them), whether dipole maps are built (effects.b0) and, with a coil table, its channels,
// spacing, the rotation centre and those channels' coil elements. Not the thread count: the raster,
// dipole maps and coil table compute each value on one thread, so they do not depend on it.
std::string object_key(const ScanPlan& plan, const phantoms::Phantom& phantom,
                       const phantoms::ScannerGeometry& scanner, const EngineOptions& options,
                       const phantoms::Grid3& grid, int n_channels);

class ObjectCache {
 public:
  // The entry if its key equals `key` (reused = true), else build() — run under the cache's lock,
  // so that concurrent scans of one key build once — which replaces the entry. The previous entry
  // is released before building (memory: one entry of a fig8 grid is ~300 MB); a scan still using
  // it keeps it alive through its shared_ptr.
  template <class Build>
  SharedObject get(const std::string& key, Build&& build, bool& reused) {
    std::lock_guard<std::mutex> lock(mutex_);
    reused = entry_.object && key == key_;
    if (reused) {
      ++hits_;
      return entry_;
    }
    ++misses_;
    entry_ = {};
    key_.clear();
    SharedObject built = build();
    entry_ = built;
    key_ = key;
    return built;
  }
  int hits() const;
  int misses() const;
  void clear();

 private:
  mutable std::mutex mutex_;
  std::string key_;
  SharedObject entry_;
  int hits_ = 0, misses_ = 0;
};

// The engine's raster stage for one scan on `grid`: the fine object and coil table (from
// options.object_cache when `cacheable` and its entry matches, else built) and the physics on them,
// with this scan's centre frequency (VoxelPhysics::set_df_ref_hz at the plan's first pose).
struct ScanObject {
  std::shared_ptr<const FineObject> object;
  VoxelPhysics physics;
  bool reused = false;
};
ScanObject scan_object(const ScanPlan& plan, const phantoms::Phantom& phantom,
                       const phantoms::ScannerGeometry& scanner, const EngineOptions& options,
                       const phantoms::Grid3& grid, int n_channels, bool cacheable);

}  // namespace pmc::seqsim
