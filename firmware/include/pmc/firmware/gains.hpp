#pragma once
// Eq. 4: k < τ_ω²/σ_θ² · t_s, the largest vector-observation gain that does not add more
// uncertainty per update than the gyro's angle random walk does.
// τ_ω: the gyro's ARW (rad/√s), σ_θ²: variance of the observed unit vector's direction (rad²),
// t_s: the update period (s). As printed, k is dimensionless: the fraction of the observed error
// corrected per update. Divided by t_s it is a loop gain in s⁻¹, the unit FilterSettings uses.

namespace pmc::firmware {

// Per-update gain bound (dimensionless), Eq. 4 as printed.
inline float eq4_gain_per_update(float arw_rad_per_sqrt_s, float sigma_theta_rad, float period_s) {
  return arw_rad_per_sqrt_s * arw_rad_per_sqrt_s / (sigma_theta_rad * sigma_theta_rad) * period_s;
}

// The same bound as a loop gain in s⁻¹ (per-update fraction / period).
inline float eq4_gain_per_s(float arw_rad_per_sqrt_s, float sigma_theta_rad, float period_s) {
  return eq4_gain_per_update(arw_rad_per_sqrt_s, sigma_theta_rad, period_s) / period_s;
}

// Integral gain (s⁻²) that makes the loop s² + k·s + ki critically damped (ζ = zeta).
inline float integral_gain_for_damping(float k_per_s, float zeta) {
  const float wn = k_per_s / (2.0f * zeta);
  return wn * wn;
}

}  // namespace pmc::firmware
