#include "pmc/tracker/protocol.hpp"

#include <cmath>
#include <cstring>

namespace pmc::tracker::protocol {
namespace {

#pragma pack(push, 1)
struct RequestWire {
  uint32_t magic;
  uint8_t version;
  uint8_t type;
  uint16_t reserved;
  uint32_t request_id;
  uint32_t reserved2;
};
struct ResponseWire {
  uint32_t magic;
  uint8_t version;
  uint8_t type;
  uint8_t status;
  uint8_t flags;
  uint32_t request_id;
  float q_wxyz[4];
  uint32_t age_us;
  uint32_t device_time_us;
  uint32_t packet_count;
  uint64_t server_time_us;
};
struct ResponseV2Wire {
  ResponseWire v1;
  float t_mm[3];
  float rate_rad_s[3];
  uint32_t scan0_device_time_us;
  uint32_t reserved;
  uint64_t scan0_server_time_us;
};
#pragma pack(pop)
static_assert(sizeof(RequestWire) == kRequestBytes);
static_assert(offsetof(RequestWire, version) == request_offset::kVersion);
static_assert(offsetof(RequestWire, type) == request_offset::kType);
static_assert(offsetof(RequestWire, reserved) == request_offset::kReserved);
static_assert(offsetof(RequestWire, request_id) == request_offset::kRequestId);
static_assert(offsetof(RequestWire, reserved2) == request_offset::kReserved2);
static_assert(sizeof(ResponseWire) == kResponseBytes);
static_assert(offsetof(ResponseWire, version) == response_offset::kVersion);
static_assert(offsetof(ResponseWire, type) == response_offset::kType);
static_assert(offsetof(ResponseWire, status) == response_offset::kStatus);
static_assert(offsetof(ResponseWire, flags) == response_offset::kFlags);
static_assert(offsetof(ResponseWire, request_id) == response_offset::kRequestId);
static_assert(offsetof(ResponseWire, q_wxyz) == response_offset::kQuat);
static_assert(offsetof(ResponseWire, age_us) == response_offset::kAge);
static_assert(offsetof(ResponseWire, device_time_us) == response_offset::kDeviceTime);
static_assert(offsetof(ResponseWire, packet_count) == response_offset::kPacketCount);
static_assert(offsetof(ResponseWire, server_time_us) == response_offset::kServerTime);
static_assert(sizeof(ResponseV2Wire) == kResponseV2Bytes);
static_assert(offsetof(ResponseV2Wire, t_mm) == response_offset::kTranslation);
static_assert(offsetof(ResponseV2Wire, rate_rad_s) == response_offset::kRate);
static_assert(offsetof(ResponseV2Wire, scan0_device_time_us) == response_offset::kScan0Device);
static_assert(offsetof(ResponseV2Wire, reserved) == response_offset::kReserved);
static_assert(offsetof(ResponseV2Wire, scan0_server_time_us) == response_offset::kScan0Server);
static_assert(sizeof(StatsCounters) == 8 * kStatsCounterCount);

// Little-endian field access, independent of host order and alignment.
template <typename T>
void put(uint8_t* p, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i) p[i] = static_cast<uint8_t>((v >> (8 * i)) & 0xFFu);
}
template <typename T>
T get(const uint8_t* p) {
  T v = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i)
    v = static_cast<T>(v | (static_cast<T>(p[i]) << (8 * i)));
  return v;
}
void put_f32(uint8_t* p, float f) {
  uint32_t bits = 0;
  std::memcpy(&bits, &f, 4);
  put<uint32_t>(p, bits);
}
float get_f32(const uint8_t* p) {
  const uint32_t bits = get<uint32_t>(p);
  float f = 0.0f;
  std::memcpy(&f, &bits, 4);
  return f;
}

uint32_t saturate_us(double s) {
  if (!(s > 0.0)) return 0;  // also NaN
  const double us = std::floor(s * 1e6);
  return us >= 4294967295.0 ? 0xFFFFFFFFu : static_cast<uint32_t>(us);
}

}  // namespace

bool is_error(ResponseStatus status) { return static_cast<uint8_t>(status) >= 16; }

const char* response_status_name(ResponseStatus status) {
  switch (status) {
    case ResponseStatus::kNoData:
      return "NO_DATA";
    case ResponseStatus::kOk:
      return "OK";
    case ResponseStatus::kStale:
      return "STALE";
    case ResponseStatus::kStatsOk:
      return "STATS";
    case ResponseStatus::kBadVersion:
      return "BAD_VERSION";
    case ResponseStatus::kBadRequest:
      return "BAD_REQUEST";
    case ResponseStatus::kBadMagic:
      return "BAD_MAGIC";
  }
  return "UNKNOWN";
}

void encode_request(const Request& r, uint8_t out[kRequestBytes]) {
  std::memset(out, 0, kRequestBytes);
  put<uint32_t>(out + request_offset::kMagic, kRequestMagic);
  out[request_offset::kVersion] = r.version;
  out[request_offset::kType] = static_cast<uint8_t>(r.type);
  put<uint32_t>(out + request_offset::kRequestId, r.request_id);
}

DecodeResult decode_request(const uint8_t in[kRequestBytes], Request* r) {
  r->request_id = get<uint32_t>(in + request_offset::kRequestId);
  r->version = in[request_offset::kVersion];
  r->type = static_cast<RequestType>(in[request_offset::kType]);
  if (get<uint32_t>(in + request_offset::kMagic) != kRequestMagic) return DecodeResult::kBadMagic;
  if (r->version != kVersion && r->version != kVersion2) return DecodeResult::kBadVersion;
  const uint8_t type = in[request_offset::kType];
  const bool known = type == static_cast<uint8_t>(RequestType::kOrientation) ||
                     type == static_cast<uint8_t>(RequestType::kStats);
  if (!known || get<uint16_t>(in + request_offset::kReserved) != 0 ||
      get<uint32_t>(in + request_offset::kReserved2) != 0) {
    return DecodeResult::kBadRequest;
  }
  return DecodeResult::kOk;
}

void encode_response(const Response& r, uint8_t out[kResponseBytes]) {
  put<uint32_t>(out + response_offset::kMagic, kResponseMagic);
  out[response_offset::kVersion] = r.version;
  out[response_offset::kType] = r.type;
  out[response_offset::kStatus] = static_cast<uint8_t>(r.status);
  out[response_offset::kFlags] = r.flags;
  put<uint32_t>(out + response_offset::kRequestId, r.request_id);
  for (int i = 0; i < 4; ++i) put_f32(out + response_offset::kQuat + 4L * i, r.q_wxyz[i]);
  put<uint32_t>(out + response_offset::kAge, r.age_us);
  put<uint32_t>(out + response_offset::kDeviceTime, r.device_time_us);
  put<uint32_t>(out + response_offset::kPacketCount, r.packet_count);
  put<uint64_t>(out + response_offset::kServerTime, r.server_time_us);
}

bool decode_response(const uint8_t in[kResponseBytes], Response* r) {
  r->version = in[response_offset::kVersion];
  r->type = in[response_offset::kType];
  r->status = static_cast<ResponseStatus>(in[response_offset::kStatus]);
  r->flags = in[response_offset::kFlags];
  r->request_id = get<uint32_t>(in + response_offset::kRequestId);
  for (int i = 0; i < 4; ++i) r->q_wxyz[i] = get_f32(in + response_offset::kQuat + 4L * i);
  r->age_us = get<uint32_t>(in + response_offset::kAge);
  r->device_time_us = get<uint32_t>(in + response_offset::kDeviceTime);
  r->packet_count = get<uint32_t>(in + response_offset::kPacketCount);
  r->server_time_us = get<uint64_t>(in + response_offset::kServerTime);
  return get<uint32_t>(in + response_offset::kMagic) == kResponseMagic &&
         (r->version == kVersion || r->version == kVersion2);
}

void encode_response_v2(const Response& r, uint8_t out[kResponseV2Bytes]) {
  encode_response(r, out);
  for (int i = 0; i < 3; ++i) {
    put_f32(out + response_offset::kTranslation + 4L * i, r.t_mm[i]);
    put_f32(out + response_offset::kRate + 4L * i, r.rate_rad_s[i]);
  }
  put<uint32_t>(out + response_offset::kScan0Device, r.scan0_device_time_us);
  put<uint32_t>(out + response_offset::kReserved, 0);
  put<uint64_t>(out + response_offset::kScan0Server, r.scan0_server_time_us);
}

namespace {
bool is_orientation_status(ResponseStatus s) {
  return s == ResponseStatus::kOk || s == ResponseStatus::kStale || s == ResponseStatus::kNoData;
}
}  // namespace

std::size_t response_bytes(const Response& h) {
  if (h.status == ResponseStatus::kStatsOk) return kStatsResponseBytes;
  if (h.version == kVersion2 && is_orientation_status(h.status)) return kResponseV2Bytes;
  return kResponseBytes;
}

bool decode_response_v2(const uint8_t in[kResponseV2Bytes], Response* r) {
  if (!decode_response(in, r) || response_bytes(*r) != kResponseV2Bytes) return false;
  for (int i = 0; i < 3; ++i) {
    r->t_mm[i] = get_f32(in + response_offset::kTranslation + 4L * i);
    r->rate_rad_s[i] = get_f32(in + response_offset::kRate + 4L * i);
  }
  r->scan0_device_time_us = get<uint32_t>(in + response_offset::kScan0Device);
  r->scan0_server_time_us = get<uint64_t>(in + response_offset::kScan0Server);
  return true;
}

void encode_stats(const StatsCounters& s, uint8_t out[8 * kStatsCounterCount]) {
  const uint64_t v[kStatsCounterCount] = {s.packets_good,
                                          s.packets_rejected,
                                          s.resync_bytes,
                                          s.packets_lost,
                                          s.bytes_in,
                                          s.queries_answered,
                                          s.requests_bad,
                                          s.connections_accepted,
                                          s.connections_timed_out,
                                          s.connections_open};
  for (std::size_t i = 0; i < kStatsCounterCount; ++i) put<uint64_t>(out + 8 * i, v[i]);
}

void decode_stats(const uint8_t in[8 * kStatsCounterCount], StatsCounters* s) {
  uint64_t* v[kStatsCounterCount] = {&s->packets_good,
                                     &s->packets_rejected,
                                     &s->resync_bytes,
                                     &s->packets_lost,
                                     &s->bytes_in,
                                     &s->queries_answered,
                                     &s->requests_bad,
                                     &s->connections_accepted,
                                     &s->connections_timed_out,
                                     &s->connections_open};
  for (std::size_t i = 0; i < kStatsCounterCount; ++i) *v[i] = get<uint64_t>(in + 8 * i);
}

Response orientation_response(uint32_t request_id, const Snapshot& snap, uint64_t server_time_us) {
  Response r;
  r.type = static_cast<uint8_t>(RequestType::kOrientation);
  r.request_id = request_id;
  r.server_time_us = server_time_us;
  r.status = snap.status == EstimateStatus::kOk      ? ResponseStatus::kOk
             : snap.status == EstimateStatus::kStale ? ResponseStatus::kStale
                                                     : ResponseStatus::kNoData;
  if (snap.status == EstimateStatus::kNoData) return r;
  std::memcpy(r.q_wxyz, snap.estimate.data.q_wxyz, sizeof r.q_wxyz);
  r.age_us = saturate_us(snap.age_s);
  r.packet_count = static_cast<uint32_t>(snap.estimate.packet_count & 0xFFFFFFFFu);
  if (snap.estimate.has_device_time) {
    r.flags = static_cast<uint8_t>(r.flags | kFlagDeviceTime);
    r.device_time_us = snap.estimate.data.device_time_us;
  }
  if (snap.estimate.format == PacketFormat::kExtended)
    r.flags = static_cast<uint8_t>(r.flags | kFlagExtended);
  return r;
}

Response orientation_response_v2(uint32_t request_id, const Snapshot& snap, double now_s,
                                 uint64_t server_time_us) {
  Response r = orientation_response(request_id, snap, server_time_us);
  r.version = kVersion2;
  if (snap.status != EstimateStatus::kNoData && snap.estimate.has_pose()) {
    const firmware::PacketData& d = snap.estimate.data;
    r.flags = static_cast<uint8_t>(r.flags | kFlagPose | kFlagRate);
    std::memcpy(r.rate_rad_s, d.rate_rad_s, sizeof r.rate_rad_s);
    if ((d.pose_flags & firmware::kPoseFlagTranslationValid) != 0) {
      r.flags = static_cast<uint8_t>(r.flags | kFlagTranslation);
      std::memcpy(r.t_mm, d.t_mm, sizeof r.t_mm);
    }
  }
  if (snap.clock.host_scan0_valid) {
    // server_time_us + (scan 0 − now) on the caller's clock, rounded to µs; invalid before the
    // server clock's own zero.
    const double us = static_cast<double>(server_time_us) + (snap.clock.host_scan0_s - now_s) * 1e6;
    if (std::isfinite(us) && us >= 0.0 && us < 1.8e19) {  // below 2^64
      r.flags = static_cast<uint8_t>(r.flags | kFlagScan0);
      r.scan0_device_time_us = snap.clock.scan0_device_time_us;
      r.scan0_server_time_us = static_cast<uint64_t>(std::floor(us + 0.5));
    }
  }
  return r;
}

Answer answer(const uint8_t request[kRequestBytes], const EstimateStore& store, double now_s,
              uint64_t server_time_us, const StatsCounters& stats, uint8_t out[kMaxResponseBytes]) {
  Request req;
  const DecodeResult d = decode_request(request, &req);
  Response r;
  r.request_id = req.request_id;
  r.server_time_us = server_time_us;
  Answer a;
  a.bytes = kResponseBytes;
  if (d == DecodeResult::kOk && req.type == RequestType::kOrientation && req.version == kVersion2) {
    r = orientation_response_v2(req.request_id, store.snapshot(now_s), now_s, server_time_us);
    encode_response_v2(r, out);
    a.bytes = kResponseV2Bytes;
    a.status = r.status;
    return a;
  }
  if (d == DecodeResult::kOk && req.type == RequestType::kOrientation) {
    r = orientation_response(req.request_id, store.snapshot(now_s), server_time_us);
  } else if (d == DecodeResult::kOk) {
    r.version = req.version;  // a stats reply has the same layout in both versions
    r.type = static_cast<uint8_t>(RequestType::kStats);
    r.status = ResponseStatus::kStatsOk;
    encode_stats(stats, out + response_offset::kStats);
    a.bytes = kStatsResponseBytes;
  } else {
    // BAD_REQUEST echoes the (known) version; BAD_VERSION and BAD_MAGIC answer in version 1.
    if (d == DecodeResult::kBadRequest) r.version = req.version;
    r.type = d == DecodeResult::kBadMagic ? 0 : static_cast<uint8_t>(req.type);
    r.status = d == DecodeResult::kBadMagic     ? ResponseStatus::kBadMagic
               : d == DecodeResult::kBadVersion ? ResponseStatus::kBadVersion
                                                : ResponseStatus::kBadRequest;
    a.close_after = d != DecodeResult::kBadRequest;
  }
  encode_response(r, out);
  a.status = r.status;
  return a;
}

}  // namespace pmc::tracker::protocol
