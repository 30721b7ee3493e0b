#pragma once
// Query protocol (docs/tracker-protocol.md): fixed-size little-endian binary messages.
// Pure functions, shared by the server, the client and the in-process virtual loop.
#include <cstddef>
#include <cstdint>

#include "pmc/tracker/store.hpp"

namespace pmc::tracker::protocol {

inline constexpr uint32_t kRequestMagic = 0x51434D50u;   // bytes "PMCQ"
inline constexpr uint32_t kResponseMagic = 0x52434D50u;  // bytes "PMCR"
inline constexpr uint8_t kVersion = 1;                   // the original 48-byte orientation reply
inline constexpr uint8_t kVersion2 = 2;  // adds translation, rate and the scan-time epoch
inline constexpr std::size_t kRequestBytes = 16;
inline constexpr std::size_t kResponseBytes = 48;    // v1 replies, every error reply, the header
inline constexpr std::size_t kResponseV2Bytes = 88;  // v2 orientation replies
inline constexpr std::size_t kStatsCounterCount = 10;
inline constexpr std::size_t kStatsResponseBytes = kResponseBytes + 8 * kStatsCounterCount;  // 128
inline constexpr std::size_t kMaxResponseBytes = kStatsResponseBytes;

namespace request_offset {
inline constexpr std::size_t kMagic = 0;       // u32
inline constexpr std::size_t kVersion = 4;     // u8
inline constexpr std::size_t kType = 5;        // u8 RequestType
inline constexpr std::size_t kReserved = 6;    // u16, must be 0
inline constexpr std::size_t kRequestId = 8;   // u32, echoed
inline constexpr std::size_t kReserved2 = 12;  // u32, must be 0
}  // namespace request_offset

namespace response_offset {
inline constexpr std::size_t kMagic = 0;         // u32
inline constexpr std::size_t kVersion = 4;       // u8
inline constexpr std::size_t kType = 5;          // u8 RequestType echoed (0 if unknown)
inline constexpr std::size_t kStatus = 6;        // u8 ResponseStatus
inline constexpr std::size_t kFlags = 7;         // u8 kFlag*
inline constexpr std::size_t kRequestId = 8;     // u32
inline constexpr std::size_t kQuat = 12;         // 4 x f32, w x y z, as stored
inline constexpr std::size_t kAge = 28;          // u32 age_us, host receipt -> reply, saturating
inline constexpr std::size_t kDeviceTime = 32;   // u32 device_time_us (kFlagDeviceTime)
inline constexpr std::size_t kPacketCount = 36;  // u32, low 32 bits of the accepted packet count
inline constexpr std::size_t kServerTime = 40;   // u64 server_time_us (CLOCK_MONOTONIC)
inline constexpr std::size_t kStats = 48;        // stats responses only: 10 x u64
// Version-2 orientation replies only (the first 48 bytes are the version-1 layout):
inline constexpr std::size_t kTranslation = 48;  // 3 x f32, mm, scanner frame
inline constexpr std::size_t kRate = 60;         // 3 x f32, rad/s, scanner frame
inline constexpr std::size_t kScan0Device = 72;  // u32 device time of scan time 0
inline constexpr std::size_t kReserved = 76;     // u32, 0
inline constexpr std::size_t kScan0Server = 80;  // u64 server_time_us of scan time 0
}  // namespace response_offset

enum class RequestType : uint8_t { kOrientation = 1, kStats = 2 };

enum class ResponseStatus : uint8_t {
  kNoData = 0,
  kOk = 1,
  kStale = 2,
  kStatsOk = 3,
  kBadVersion = 16,  // magic fine, version unknown: answered, then the connection is closed
  kBadRequest = 17,  // unknown type or nonzero reserved bytes: answered, connection kept
  kBadMagic = 18,    // not our protocol: answered, then the connection is closed
};
bool is_error(ResponseStatus status);
const char* response_status_name(ResponseStatus status);

inline constexpr uint8_t kFlagDeviceTime = 0x01;  // device_time_us valid (extended packet)
inline constexpr uint8_t kFlagExtended = 0x02;    // newest packet was extended format
// Version-2 replies only:
inline constexpr uint8_t kFlagPose = 0x04;         // newest packet was pose format
inline constexpr uint8_t kFlagTranslation = 0x08;  // translation valid (the device measured it)
inline constexpr uint8_t kFlagRate = 0x10;         // angular rate valid (pose packet)
inline constexpr uint8_t kFlagScan0 = 0x20;        // scan-time epoch valid (both fields)

struct Request {
  uint8_t version = kVersion;
  RequestType type = RequestType::kOrientation;
  uint32_t request_id = 0;
};

struct Response {
  uint8_t version = kVersion;
  uint8_t type = 0;
  ResponseStatus status = ResponseStatus::kNoData;
  uint8_t flags = 0;
  uint32_t request_id = 0;
  float q_wxyz[4] = {0.0f, 0.0f, 0.0f, 0.0f};
  uint32_t age_us = 0;
  uint32_t device_time_us = 0;
  uint32_t packet_count = 0;
  uint64_t server_time_us = 0;
  // Version 2 only (zero in version-1 replies); each valid with its flag bit.
  float t_mm[3] = {0.0f, 0.0f, 0.0f};        // kFlagTranslation
  float rate_rad_s[3] = {0.0f, 0.0f, 0.0f};  // kFlagRate
  uint32_t scan0_device_time_us = 0;         // kFlagScan0
  uint64_t scan0_server_time_us = 0;         // kFlagScan0

  bool translation_valid() const { return (flags & kFlagTranslation) != 0; }
  bool rate_valid() const { return (flags & kFlagRate) != 0; }
  bool scan0_valid() const { return (flags & kFlagScan0) != 0; }
};

// Server counters returned by a stats request, in wire order.
struct StatsCounters {
  uint64_t packets_good = 0;
  uint64_t packets_rejected = 0;
  uint64_t resync_bytes = 0;
  uint64_t packets_lost = 0;
  uint64_t bytes_in = 0;
  uint64_t queries_answered = 0;
  uint64_t requests_bad = 0;
  uint64_t connections_accepted = 0;
  uint64_t connections_timed_out = 0;
  uint64_t connections_open = 0;
};

enum class DecodeResult { kOk, kBadMagic, kBadVersion, kBadRequest };

void encode_request(const Request& request, uint8_t out[kRequestBytes]);
// Fills *request (request_id and version even on kBadVersion/kBadRequest, so errors echo them).
DecodeResult decode_request(const uint8_t in[kRequestBytes], Request* request);

// The 48-byte header (all of a version-1 or error reply); response.version is written as it is.
void encode_response(const Response& response, uint8_t out[kResponseBytes]);
// A version-2 orientation reply: the header and the version-2 fields.
void encode_response_v2(const Response& response, uint8_t out[kResponseV2Bytes]);
// The header. False on a wrong magic or a version other than 1 and 2; the other fields are
// reported as they are (the version-2 fields are left untouched).
bool decode_response(const uint8_t in[kResponseBytes], Response* response);
// The whole size of the reply whose 48-byte header this is: 128 for STATS, 88 for a version-2
// OK/STALE/NO_DATA, else 48. Needs a header decode_response accepted.
std::size_t response_bytes(const Response& header);
// A version-2 orientation reply: false unless decode_response accepts the header and it is a
// version-2 OK/STALE/NO_DATA reply; then the version-2 fields are filled too. Safe on any bytes.
bool decode_response_v2(const uint8_t in[kResponseV2Bytes], Response* response);
void encode_stats(const StatsCounters& stats, uint8_t out[8 * kStatsCounterCount]);
void decode_stats(const uint8_t in[8 * kStatsCounterCount], StatsCounters* stats);

// The server's whole request logic: answer one 16-byte request from the store at time now_s.
struct Answer {
  std::size_t bytes = 0;  // reply size written to out: 48, 88 for v2 orientation, 128 for stats
  ResponseStatus status = ResponseStatus::kBadMagic;
  bool close_after = false;  // framing can no longer be trusted: close after replying
};
Answer answer(const uint8_t request[kRequestBytes], const EstimateStore& store, double now_s,
              uint64_t server_time_us, const StatsCounters& stats, uint8_t out[kMaxResponseBytes]);

// The version-1 orientation reply, byte for byte as before version 2 existed.
Response orientation_response(uint32_t request_id, const Snapshot& snapshot,
                              uint64_t server_time_us);
// The version-2 reply: the version-1 fields (flags bits 0-1 as there), plus translation and rate
// of a pose packet and the scan-time epoch, mapped onto server_time_us from the caller's clock
// (now_s is the caller's clock at server_time_us).
Response orientation_response_v2(uint32_t request_id, const Snapshot& snapshot, double now_s,
                                 uint64_t server_time_us);

}  // namespace pmc::tracker::protocol
