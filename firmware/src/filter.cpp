#include "pmc/firmware/filter.hpp"

#include "pmc/firmware/triad.hpp"

namespace pmc::firmware {
namespace {

Vec3 counts(const RawSample& s, int first, float per_count) {
  return {static_cast<float>(s.raw[first]) * per_count,
          static_cast<float>(s.raw[first + 1]) * per_count,
          static_cast<float>(s.raw[first + 2]) * per_count};
}

// Mahony's vector error: measured × predicted, both in the device frame.
Vec3 b0_error(const FilterState& st, Vec3 mag_unit) {
  return cross(mag_unit, rotate_inverse(st.q_scanner_from_device, st.h.row[2]));
}

// Gravity error. Compensated: the reference keeps the measured component along B0 (Eq. 3:
// z = h3·R(q̂)·â) and puts the rest, √(1 − z²), on h2, so an acceleration along B0 or a gravity
// that is not ⊥ B0 produces no error; the remaining error acts (almost, exactly with projection)
// only about B0.
Vec3 gravity_error(const FilterState& st, const FilterSettings& cfg, Vec3 accel_unit,
                   Vec3 mag_unit) {
  const Quat q = st.q_scanner_from_device;
  Vec3 up_scanner{};
  if (cfg.gravity_mode == GravityMode::kPlainMahony) {
    normalize(scale(cfg.gravity_scanner, -1.0f), &up_scanner);  // nonzero: checked at init
  } else {
    float z = dot(st.h.row[2], rotate(q, accel_unit));
    z = z > 1.0f ? 1.0f : (z < -1.0f ? -1.0f : z);
    up_scanner = add(scale(st.h.row[1], sqrtf(1.0f - z * z)), scale(st.h.row[2], z));
  }
  const Vec3 e = cross(accel_unit, rotate_inverse(q, up_scanner));
  if (cfg.gravity_mode == GravityMode::kExactProjection) return scale(mag_unit, dot(e, mag_unit));
  return e;
}

void integrate(FilterState* st, Vec3 omega_rad_s, float dt_s) {
  const Quat dq{0.0f, omega_rad_s.x * 0.5f * dt_s, omega_rad_s.y * 0.5f * dt_s,
                omega_rad_s.z * 0.5f * dt_s};
  const Quat q = st->q_scanner_from_device;
  const Quat d = q_mul(q, dq);
  st->q_scanner_from_device = q_normalized({q.w + d.w, q.x + d.x, q.y + d.y, q.z + d.z});
}

// The calibrated attitude-dependent part K·b̂0_D of the gyro bias.
Vec3 attitude_bias(const FilterState& st, const FilterSettings& cfg) {
  return mul(cfg.gyro_b0_bias_rad_s, rotate_inverse(st.q_scanner_from_device, st.h.row[2]));
}

void accumulate(StartupAccumulator* acc, const SensorVectors& v) {
  acc->gyro_sum = add(acc->gyro_sum, v.gyro_rad_s);
  acc->accel_sum = add(acc->accel_sum, v.accel);
  acc->mag_sum = add(acc->mag_sum, v.mag);
  ++acc->count;
}

void finish_startup(FilterState* st, const FilterSettings& cfg) {
  const StartupAccumulator& acc = st->startup;
  if (acc.count > 0) {
    const float inv = 1.0f / static_cast<float>(acc.count);
    orientation_from_vectors(st->h, acc.accel_sum, acc.mag_sum, &st->q_scanner_from_device);
    st->gyro_bias_rad_s = sub(scale(acc.gyro_sum, inv), attitude_bias(*st, cfg));
  }
  st->phase = FilterPhase::kRunning;
}

}  // namespace

void filter_init(FilterState* state, const FilterSettings& settings) {
  *state = FilterState{};
  state->q_scanner_from_device = kQuatIdentity;
  const bool ok = make_reference_frame(settings.b0_scanner, settings.gravity_scanner, &state->h);
  if (!ok)
    state->phase = FilterPhase::kBadConfig;
  else
    state->phase = settings.startup_enabled ? FilterPhase::kWaiting : FilterPhase::kRunning;
}

SensorVectors sensor_vectors(const FilterSettings& cfg, const RawSample& s) {
  return {counts(s, 3, cfg.scales.gyro_rad_s_per_count),
          apply_calibration(cfg.accel_calibration, counts(s, 0, cfg.scales.accel_mps2_per_count)),
          apply_calibration(cfg.mag_calibration, counts(s, 6, cfg.scales.mag_tesla_per_count))};
}

Vec3 total_bias(const FilterState& st, const FilterSettings& cfg) {
  return add(st.gyro_bias_rad_s, attitude_bias(st, cfg));
}

void filter_step(FilterState* st, const FilterSettings& cfg, const SensorVectors& v) {
  const float dt_s = 1.0f / cfg.sample_rate_hz;
  Vec3 a{}, m{};
  Vec3 e_b0{0.0f, 0.0f, 0.0f}, e_g{0.0f, 0.0f, 0.0f};
  const bool have_m = normalize(v.mag, &m);
  if (have_m) e_b0 = b0_error(*st, m);
  if (have_m && normalize(v.accel, &a)) e_g = gravity_error(*st, cfg, a, m);
  const Vec3 e = add(scale(e_b0, cfg.k_b0_per_s), scale(e_g, cfg.k_gravity_per_s));
  const Vec3 bias_rate = add(scale(e_b0, cfg.ki_b0_per_s2), scale(e_g, cfg.ki_gravity_per_s2));
  st->gyro_bias_rad_s = sub(st->gyro_bias_rad_s, scale(bias_rate, dt_s));
  st->last_error = e;
  integrate(st, add(sub(v.gyro_rad_s, total_bias(*st, cfg)), e), dt_s);
}

void filter_update(FilterState* st, const FilterSettings& cfg, const RawSample& sample) {
  filter_update_vectors(st, cfg, sensor_vectors(cfg, sample));
}

void filter_update_vectors(FilterState* st, const FilterSettings& cfg, const SensorVectors& v) {
  const float t_s = static_cast<float>(st->sample_count) / cfg.sample_rate_hz;
  ++st->sample_count;
  switch (st->phase) {
    case FilterPhase::kBadConfig:
      return;
    case FilterPhase::kRunning:
      filter_step(st, cfg, v);
      return;
    case FilterPhase::kWaiting:
    case FilterPhase::kAveraging:
      break;
  }
  if (t_s >= cfg.startup_end_s) {
    finish_startup(st, cfg);
    filter_step(st, cfg, v);
    return;
  }
  if (t_s >= cfg.startup_begin_s) {
    st->phase = FilterPhase::kAveraging;
    accumulate(&st->startup, v);
  }
  // Until the filter runs, show the instantaneous Eq. 1 orientation.
  orientation_from_vectors(st->h, v.accel, v.mag, &st->q_scanner_from_device);
}

}  // namespace pmc::firmware
