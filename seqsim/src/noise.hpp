#pragma once
// Receiver noise (noise.cpp): the engine adds it to the finished lines at the SNR asked for.
#include <cstdint>

#include "pmc/seqsim/fine_object.hpp"

namespace pmc::seqsim::detail {

// Complex Gaussian noise of E|n|² = sd² on lines [0, n_lines) of ks (a cancelled scan keeps its
// incomplete lines at zero). Counter-based: sample (line, coil, n) draws the same numbers for a
// seed whatever the thread count or schedule.
void add_noise(KSpace& ks, double sd, std::uint64_t seed, int n_lines);

// The mean root-sum-of-squares signal magnitude over the phantom's "flesh" voxels (every labelled
// voxel when it has none) at pose frame f: the signal the SNR refers to.
double mean_flesh_signal(const VoxelPhysics& physics, const phantoms::Phantom& phantom,
                         const PoseFrame& f);

}  // namespace pmc::seqsim::detail
