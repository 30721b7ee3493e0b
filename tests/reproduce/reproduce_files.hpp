// Readers for the files `pmcsim reproduce` writes, shared by the quick run's test and the full-size
// acceptance: CSV rows by column name, and every non-finite value in a run's CSV files.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace pmc::test::reproduce {

namespace fs = std::filesystem;

using Row = std::map<std::string, std::string>;

// The cells of one CSV line: commas inside double quotes belong to the cell, "" is a quote, and
// the quotes around a cell are removed.
inline std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> cells(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (c == '"') {
      if (quoted && i + 1 < line.size() && line[i + 1] == '"')
        cells.back() += line[++i];
      else
        quoted = !quoted;
    } else if (c == ',' && !quoted) {
      cells.emplace_back();
    } else {
      cells.back() += c;
    }
  }
  return cells;
}

// The rows of a CSV file ('#' lines skipped), each a map column → cell.
inline std::vector<Row> read_rows(const fs::path& p) {
  std::ifstream f(p);
  EXPECT_TRUE(f.good()) << "cannot read " << p;
  std::string line;
  std::vector<std::string> cols;
  std::vector<Row> rows;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> cells = split_csv_line(line);
    if (cols.empty()) {
      cols = cells;
      continue;
    }
    EXPECT_EQ(cells.size(), cols.size()) << p << ": " << line;
    Row r;
    for (std::size_t i = 0; i < cols.size() && i < cells.size(); ++i) r[cols[i]] = cells[i];
    rows.push_back(r);
  }
  return rows;
}

// summary.csv's value of KEY ("" when absent).
inline std::string summary_value(const fs::path& dir, const std::string& key) {
  for (const Row& r : read_rows(dir / "summary.csv"))
    if (r.count("key") && r.at("key") == key && r.count("value")) return r.at("value");
  return "";
}

// A cell that must be a finite number.
inline double cell(const Row& r, const std::string& key) {
  const auto it = r.find(key);
  if (it == r.end()) {
    ADD_FAILURE() << "no column " << key;
    return std::numeric_limits<double>::quiet_NaN();
  }
  char* end = nullptr;
  const double v = std::strtod(it->second.c_str(), &end);
  EXPECT_TRUE(end != it->second.c_str() && *end == '\0' && std::isfinite(v))
      << key << " = '" << it->second << "'";
  return v;
}

// Every token of every CSV file under DIR (cells, and the key=value words of '#' lines such as a
// scan log's summary) that reads as NaN or an infinity: "FILE:LINE: TOKEN" each.
inline std::vector<std::string> non_finite_values(const fs::path& dir) {
  std::vector<std::string> bad;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().extension() != ".csv") continue;
    std::ifstream f(e.path());
    std::string line;
    for (int n = 1; std::getline(f, line); ++n) {
      std::string token;
      auto check = [&] {
        std::string t = token;
        t.erase(std::remove(t.begin(), t.end(), '"'), t.end());
        const auto eq = t.find('=');
        if (eq != std::string::npos) t = t.substr(eq + 1);
        std::string lower = t;
        for (char& c : lower) c = char(std::tolower(static_cast<unsigned char>(c)));
        if (!lower.empty() && (lower[0] == '+' || lower[0] == '-')) lower = lower.substr(1);
        const bool word = lower == "nan" || lower == "inf" || lower == "infinity";
        char* end = nullptr;
        const double v = std::strtod(t.c_str(), &end);
        const bool number = end != t.c_str() && *end == '\0';
        if (word || (number && !std::isfinite(v)))
          bad.push_back(fs::relative(e.path(), dir).string() + ":" + std::to_string(n) + ": " +
                        token);
        token.clear();
      };
      for (char c : line) {
        if (c == ',' || c == ' ' || c == '(' || c == ')' || c == ';')
          check();
        else
          token += c;
      }
      check();
    }
  }
  return bad;
}

}  // namespace pmc::test::reproduce
