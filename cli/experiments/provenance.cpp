#include "provenance.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

#include "pmc/board/emulator.hpp"
#include "pmc/core/error.hpp"
#include "pmc/loop/virtual_tracker.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/protocol.hpp"
#include "reproduce.hpp"

namespace pmc::experiments {
namespace {

const char* const kMeasured = "measured";
const char* const kModel = "model";

// The virtual clock's timing outcomes (misses, ages) restate its delay model — a distribution
// recorded on a real socket — so they are the model's predictions, not measurements; the loop
// measured with real processes is the loop_* keys.
const char* const kVirtual =
    "the virtual clock's prediction: this run's simulated loop with query delays drawn from "
    "data/query_delay_us.csv (or --query-delays); measured on real processes: loop_*";

const std::map<std::string, Origin>& summary_table() {
  static const std::map<std::string, Origin> t = {
      {"abstract_angle_gap_deg",
       {kMeasured,
        "Table I of this run: max over the tests of |sensor angle − registration angle|"}},
      {"max_sensor_reg_angle_gap_deg",
       {kMeasured,
        "Table I of this run: max over the tests of |sensor angle − registration angle|"}},
      {"axis_offset_deg",
       {kMeasured, "Table I of this run: max over the tests of the sensor/registration axis gap"}},
      {"sensor_smaller_all_tests",
       {kMeasured,
        "Table I of this run: sensor angle < registration angle in every test; the device's "
        "compliance_fraction is fitted to this Table I result (model_parameters.csv)"}},
      {"latency_bound_ms", {kModel, std::string("max estimate age: ") + kVirtual}},
      {"missed_updates", {kModel, std::string("misses: ") + kVirtual}},
      {"query_reply_ms",
       {kModel,
        "the virtual clock's mean round trip: data/query_delay_us.csv (or --query-delays)"}},
      {"packet_rate_hz", {kModel, "the emulated device's configured sample rate and baud rate"}},
      {"post_processing", {kModel, "this run's configuration (--no-overlap)"}},
      {"protocols", {kModel, "this run's configuration (protocol presets and overrides)"}},
      {"wall_s", {kMeasured, "this run's wall time, host clock"}},
      {"loop_packets_per_s",
       {kMeasured, "real processes: the tracker's packets_good over the real-time TR loop"}},
      {"loop_query_p50_us", {kMeasured, "real processes: back-to-back queries over TCP loopback"}},
      {"loop_query_p99_us", {kMeasured, "real processes: back-to-back queries over TCP loopback"}},
      {"loop_query_p999_us", {kMeasured, "real processes: back-to-back queries over TCP loopback"}},
      {"loop_realtime_trs", {kMeasured, "real processes: the real-time TR loop"}},
      {"loop_realtime_misses", {kMeasured, "real processes: the real-time TR loop"}},
      {"loop_realtime_age_p50_ms", {kMeasured, "real processes: the real-time TR loop"}},
      {"loop_realtime_age_max_ms", {kMeasured, "real processes: the real-time TR loop"}},
      {"loop_measure_wall_s", {kMeasured, "real processes: wall time of the loop measurement"}},
      {"loop_setup", {kModel, "this run's configuration of the loop measurement"}},
      {"fig8_tests", {kModel, "this run's configuration (--tests)"}},
      {"fig9_levels", {kModel, "this run's configuration (--levels)"}},
      {"frame_loo_residual_max_deg",
       {kMeasured,
        "frame_calibration.csv: max over the tests of |log(A_reg (X B_sensor X^T)^T)| with X "
        "fitted on the other tests"}},
      {"frame_loo_axis_gap_max_deg",
       {kMeasured,
        "frame_calibration.csv: max over the tests of the axis gap after leave-one-out X"}},
      {"frame_residual_max_before_deg",
       {kMeasured, "frame_calibration.csv: max over the tests of |log(A_reg B_sensor^T)| (X = I)"}},
      {"frame_loo_tests",
       {kModel, "this run's configuration: tests judged leave-one-out (a fit needs two others)"}},
  };
  return t;
}

// Columns by file; "*" stands for a column prefix given as "prefix*".
const std::map<std::string, std::map<std::string, Origin>>& column_table() {
  const Origin id{kModel, "identifier: this run's configuration"};
  const Origin reg{kMeasured, "rigid registration (ITK) of this run's initial and final images"};
  const Origin sensor{kMeasured,
                      "the device's fused orientation, this run's simulated sensors: final vs "
                      "initial"};
  const Origin truth{kModel, "ground truth: the motion scenario the run was given (an input)"};
  const Origin img{kMeasured, "this run's reconstructed images over the noiseless object mask"};
  const Origin floor{kMeasured,
                     "this run: the same comparison between reference scans that differ only in "
                     "noise (mean or SD over the draws)"};
  const Origin virt{kModel, kVirtual};
  const Origin err{kMeasured, "this run: the served estimate against the ground truth"};
  const Origin plan{kModel, "the engine's plan for the scan (time nodes, grids, chunks)"};
  const Origin est{kModel,
                   "the engine's cost model (cli/experiments/engine_cost.cpp, constants fitted "
                   "to benchmark runs)"};
  const Origin cpu{kMeasured, "this run's process CPU clock"};
  using Columns = std::map<std::string, Origin>;
  // A file's columns: the shared groups below plus its own.
  const auto with = [](Columns own, const Columns& shared) {
    own.insert(shared.begin(), shared.end());
    return own;
  };
  const Columns floors{{"nrmse_noise_floor", floor},
                       {"nrmse_noise_floor_sd", floor},
                       {"ssim_noise_floor", floor},
                       {"ssim_noise_floor_sd", floor}};
  const Columns sensor_errors{
      {"test", id},
      {"sensor_angle_deg", sensor},
      {"true_angle_deg", truth},
      {"angle_err_deg", {kMeasured, "this run: sensor angle − true angle"}},
      {"axis_err_deg", {kMeasured, "this run: sensor axis against the true axis"}},
      {"err_rms_deg", err}};
  static const std::map<std::string, Columns> t = {
      {"table1.csv",
       {{"test", id},
        {"reg_angle_deg", reg},
        {"reg_axis_x", reg},
        {"reg_axis_y", reg},
        {"reg_axis_z", reg},
        {"sensor_angle_deg", sensor},
        {"sensor_axis_x", sensor},
        {"sensor_axis_y", sensor},
        {"sensor_axis_z", sensor},
        {"true_angle_deg", truth},
        {"true_axis_x", truth},
        {"true_axis_y", truth},
        {"true_axis_z", truth}}},
      {"frame_pairs.csv",
       {{"sensor_qw", sensor},
        {"sensor_qx", sensor},
        {"sensor_qy", sensor},
        {"sensor_qz", sensor},
        {"reg_qw", reg},
        {"reg_qx", reg},
        {"reg_qy", reg},
        {"reg_qz", reg}}},
      {"frame_calibration.csv",
       {{"test", id},
        {"fit_tests", id},
        {"frame_angle_deg",
         {kMeasured, "this run: X fitted (Kabsch) on the other tests' Table I rotations"}},
        {"fit_residual_rms_deg", {kMeasured, "this run: the leave-one-out fit's own residual"}},
        {"residual_before_deg", {kMeasured, "this run: |log(A_reg B_sensor^T)|, X = I"}},
        {"residual_after_deg",
         {kMeasured, "this run: |log(A_reg (X B_sensor X^T)^T)|, X fitted on the other tests"}},
        {"angle_gap_deg",
         {kMeasured, "this run: sensor angle - registration angle (X does not change it)"}},
        {"axis_gap_before_deg", {kMeasured, "this run: sensor axis against registration axis"}},
        {"axis_gap_after_deg",
         {kMeasured, "this run: X times the sensor axis against registration axis"}}}},
      {"fig8_metrics.csv", with({{"test", id},
                                 {"nrmse_corrected", img},
                                 {"ssim_corrected", img},
                                 {"nrmse_final", img},
                                 {"ssim_final", img}},
                                floors)},
      {"fig9_metrics.csv",
       with(
           {{"level", id},
            {"nrmse_corrected", img},
            {"nrmse_uncorrected", img},
            {"ssim_corrected", img},
            {"ssim_uncorrected", img},
            {"misses", virt},
            {"trs", virt},
            {"age_p50_ms", virt},
            {"age_max_ms", virt},
            {"err_rms_deg", err},
            {"err_max_deg", err},
            {"delay_fit_ms", {kMeasured, "this run: the lag that best aligns estimate and truth"}}},
           floors)},
      {"loop_kinds.csv",
       {{"kind", id},
        {"dof", id},
        {"predict", id},
        {"gate", id},
        {"trs", virt},
        {"misses", virt},
        {"rejected", {kMeasured, "this run: replies the rejection gate held back"}},
        {"err_rms_deg", err},
        {"err_rms_deg_moving", err},
        {"err_rms_deg_static", err},
        {"err_rms_deg_unpredicted", err},
        {"delay_fit_ms", {kMeasured, "this run: the lag that best aligns estimate and truth"}},
        {"t_err_rms_mm",
         {kMeasured,
          "this run: the applied FOV shift against the true one (0 applied at 3 DOF)"}}}},
      {"spin_history.csv",
       {{"case", id},
        {"spin_history", id},
        {"nrmse_object", img},
        {"nrmse_edge_bands", img},
        {"edge_band_voxels", {kMeasured, "this run: object voxels within the slab-edge bands"}},
        {"slab_mm", {kModel, "the case's protocol (an input)"}},
        {"slab_displacement_mm",
         {kModel,
          "ground truth: the scenario's largest change of an object point's slab coordinate"}},
        {"history_nodes", plan},
        {"history_max_deviation",
         {kMeasured,
          "this run's engine: the spin history's largest deviation from steady state"}}}},
      {"ablation.csv", with({{"imperfection", id}}, sensor_errors)},
      {"compliance_sweep.csv",
       with({{"scale", id},
             {"compliance_fraction",
              {kModel,
               "the swept model parameter: the fitted default (model_parameters.csv) × scale"}}},
            sensor_errors)},
      {"scans.csv",
       {{"scan", id},
        {"lines", plan},
        {"nodes", plan},
        {"fine_grid", plan},
        {"oversampled", plan},
        {"chunks", plan},
        {"coils_per_chunk", plan},
        {"segments", plan},
        {"reuse_of", plan},
        {"est_cpu_s", est},
        {"est_fft_fill_s", est},
        {"est_gather_s", est},
        {"tr_loop_cpu_s", cpu},
        {"physics_cpu_s", cpu},
        {"physics_wall_s", {kMeasured, "this run's host clock"}},
        {"cpu_raster_s", cpu},
        {"cpu_fill_s", cpu},
        {"cpu_fft_s", cpu},
        {"cpu_gather_s", cpu},
        {"object_reused", {kMeasured, "this run: whether the object cache served the scan"}},
        {"shares_nodes_with", plan},
        {"history_nodes",
         {kMeasured, "this run: the time nodes the spin history added when the engine ran"}}}},
      {"summary.csv",
       {{"key", id},
        {"value", {kMeasured, "per key: see its provenance column"}},
        {"provenance", {kModel, "this table (cli/experiments/provenance.cpp)"}},
        {"source", {kModel, "this table (cli/experiments/provenance.cpp)"}}}},
      {"model_parameters.csv",
       {{"parameter", id},
        {"value", {kModel, "per parameter: see its provenance and source columns"}},
        {"unit", id},
        {"provenance", {kModel, "this table (cli/experiments/provenance.cpp)"}},
        {"source", {kModel, "this table (cli/experiments/provenance.cpp)"}}}},
  };
  return t;
}

std::vector<std::string> split_header(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty() && item.back() == '\r') item.pop_back();
    out.push_back(item);
  }
  return out;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

Origin summary_origin(const std::string& key) {
  const auto& t = summary_table();
  const auto it = t.find(key);
  if (it == t.end())
    throw internal_error("reproduce: summary key '" + key +
                         "' has no provenance (add it to cli/experiments/provenance.cpp)");
  return it->second;
}

Origin column_origin(const std::string& file, const std::string& column) {
  const auto& t = column_table();
  const auto f = t.find(file);
  if (f == t.end())
    throw internal_error("reproduce: " + file +
                         " has no provenance table (add it to cli/experiments/provenance.cpp)");
  const auto c = f->second.find(column);
  if (c == f->second.end())
    throw internal_error("reproduce: column '" + column + "' of " + file +
                         " has no provenance (add it to cli/experiments/provenance.cpp)");
  return c->second;
}

void write_provenance(const std::string& dir) {
  std::set<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (e.is_regular_file() && e.path().extension() == ".csv" && name != "provenance.csv")
      files.insert(name);
  }
  std::string out = "file,column,provenance,source\n";
  for (const auto& name : files) {
    std::ifstream in(dir + "/" + name);
    std::string header;
    while (std::getline(in, header) && !header.empty() && header[0] == '#') {
    }
    for (const auto& column : split_header(header)) {
      const Origin o = column_origin(name, column);
      out += csv_field(name) + "," + csv_field(column) + "," + o.provenance + "," +
             csv_field(o.source) + "\n";
    }
  }
  write_text_atomic(dir + "/provenance.csv", out);
}

void write_model_parameters(const std::string& dir, const ReproduceOptions& opt) {
  const board::DeviceConfig dev = board::DeviceConfig::defaults(board::Imperfections::kAll);
  const board::BoardConfig& b = dev.board;
  const seqsim::EngineOptions engine;
  const int coils =
      opt.coils.value_or(opt.quick ? 1 : engine.physics.n_coils);  // as reproduce_util.cpp
  const phantoms::ScannerGeometry scanner = phantoms::ScannerGeometry::defaults(coils);
  loop::QueryDelayModel delays;
  if (opt.query_delays) delays.recorded = opt.query_delays;
  struct Row {
    std::string name, value, unit, provenance, source;
  };
  const char* const datasheet = "model";
  const std::vector<Row> rows = {
      {"device sample rate", num(b.sample_rate_hz), "Hz", "paper", "III-B: 300 packets per second"},
      {"device serial rate", num(dev.baud), "baud", "paper", "III-B: 460800 bps"},
      {"device filter time", num(dev.filter_time_s * 1e3), "ms", "paper",
       "III-B: about 900 µs from sample to first byte"},
      {"accelerometer noise density", num(b.accel.noise_density_ug_per_sqrt_hz), "µg/√Hz",
       datasheet, "datasheet: InvenSense MPU-6000 class consumer IMU"},
      {"accelerometer low-pass delay", num(b.accel.lpf_delay_ms), "ms", datasheet,
       "datasheet: MPU-6000 DLPF_CFG=2"},
      {"gyro noise density", num(b.gyro.noise_density_dps_per_sqrt_hz), "dps/√Hz", datasheet,
       "datasheet: MPU-6000 angle random walk"},
      {"gyro orientation-dependent bias ⊥ B0", num(b.gyro.orientation_bias_perp_dps), "dps",
       "paper", "the paper's ±4 dps gyro bias in the scanner"},
      {"gyro low-pass delay", num(b.gyro.lpf_delay_ms), "ms", datasheet,
       "datasheet: MPU-6000 DLPF_CFG=2"},
      {"magnetometer noise", num(b.mag.noise_mT), "mT", kModel,
       "physics: a 3-axis Hall sensor at ±4 T full scale"},
      {"gradient field at the device", num(b.mag.gradient_field_mT), "mT", kModel,
       "physics: ~10 mT/m readout at ~0.1 m from isocentre"},
      {"device clock error", num(b.mech.clock_error_ppm), "ppm", kModel,
       "datasheet class: internal RC oscillator, ±1 %"},
      {"mount creep", num(b.mech.creep_deg), "deg", kModel,
       "chosen: the cable's load slowly rotates the mount (tau " + num(b.mech.creep_tau_s) +
           " s); not fitted"},
      {"mount compliance fraction", num(b.mech.compliance_fraction), "", kModel,
       "fitted to Table I by hand: the paper's sensor angles are 1.3–3.0 % smaller than its "
       "registration angles in tests 0–2 (5.2–5.6 % in tests 3–4); 1.5 % was chosen in that "
       "range, not by a least-squares fit. The device turns that much less than the object, so "
       "this run's 'sensor smaller than registration' follows from it"},
      {"sensor misalignment (magnetometer)", num(b.mech.mag_misalignment_deg.norm()), "deg", kModel,
       "chosen: a separate Hall chip on the PCB; not fitted"},
      {"B0 tilt from gradient z", num(b.mech.b0_tilt_deg), "deg", kModel,
       "chosen: a scanner's alignment class; not fitted"},
      {"B0", num(scanner.b0_tesla), "T", "paper", "the paper's 3 T scanner"},
      {"receive coils", std::to_string(coils), "", kModel,
       opt.quick ? "the quick protocol's one coil" : "chosen: an 8-element head ring"},
      {"stationary image SNR", num(engine.physics.snr), "", kModel,
       "chosen: mean flesh signal over noise SD of the stationary combined image; not fitted"},
      {"query delay distribution", num(delays.mean_ms()), "ms (mean)", kModel,
       opt.query_delays ? "--query-delays file"
                        : "recorded on a real socket: data/query_delay_us.csv "
                          "(bench/record_query_delays.sh)"},
      {"TR, fig9 preset", num(seqsim::preset_protocol("fig9").tr_ms), "ms", "paper",
       "the paper's Fig 9 protocol"},
      {"TR, fig8 preset", num(seqsim::preset_protocol("fig8").tr_ms), "ms", "paper",
       "the paper's Fig 8 protocol"},
  };
  std::string out = "parameter,value,unit,provenance,source\n";
  for (const auto& r : rows)
    out += csv_field(r.name) + "," + csv_field(r.value) + "," + csv_field(r.unit) + "," +
           r.provenance + "," + csv_field(r.source) + "\n";
  write_text_atomic(dir + "/model_parameters.csv", out);
}

}  // namespace pmc::experiments
