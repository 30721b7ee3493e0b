#pragma once
// What every bad-input test asserts of one run, shared by the raw, text and NIfTI tables.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "bad_files.hpp"
#include "e2e_util.hpp"

namespace pmc::e2e {

// Places the variant at dir/name and returns its path.
inline std::string materialise(const BadFile& b, const TempDir& dir, const std::string& name) {
  const std::string path = dir / name;
  if (b.kind == BadFile::Kind::kDirectory) std::filesystem::create_directory(path);
  if (b.kind == BadFile::Kind::kBytes) write_bytes(path, b.bytes);
  return path;
}

// One line on stderr naming the input, exit 2, no crash or hang, nothing under the output's name
// (an empty `output` skips that check).
inline void expect_bad_input(const RunResult& r, const std::string& command,
                             const std::string& input, const std::string& output,
                             const std::string& what) {
  SCOPED_TRACE(command + " <- " + what);
  EXPECT_EQ(r.signal, 0) << "killed by signal " << r.signal << "; stderr: " << r.err;
  EXPECT_FALSE(r.timed_out);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  const auto err = lines(r.err);
  ASSERT_EQ(err.size(), 1u) << "stderr:\n" << r.err;
  EXPECT_EQ(err[0].rfind("pmcsim " + command + ": ", 0), 0u) << err[0];
  EXPECT_NE(err[0].find(input), std::string::npos) << "message does not name the file: " << err[0];
  if (!output.empty()) {
    EXPECT_FALSE(exists(output)) << output;
    EXPECT_FALSE(exists(output + ".partial")) << output << ".partial";
  }
}

}  // namespace pmc::e2e
