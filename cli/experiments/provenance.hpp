#pragma once
// Provenance of every number `pmcsim reproduce` reports (docs/reproduce.md, "Provenance"): each is
// `measured` (computed from this run's data), `model` (a model input, a fitted parameter or the
// run's configuration) or `paper` (quoted from the paper), with its source. One table here per
// output, so that a new summary key or CSV column without a provenance is an internal error when
// the report is written, never an unlabelled number.
#include <string>

namespace pmc::experiments {

struct ReproduceOptions;

struct Origin {
  std::string provenance;  // measured | model | paper
  std::string source;
};

// The provenance of a summary.csv key. Throws pmc::internal_error for a key not in the table.
Origin summary_origin(const std::string& key);

// The provenance of a column of one of reproduce's CSV files (by file name, e.g. "table1.csv").
// Throws pmc::internal_error for a file or column not in the table.
Origin column_origin(const std::string& file, const std::string& column);

// DIR/provenance.csv (file,column,provenance,source): every column of every other CSV file in DIR,
// read from the files' headers.
void write_provenance(const std::string& dir);

// DIR/model_parameters.csv (parameter,value,unit,provenance,source): every device, scanner and
// loop parameter that shapes a headline number, with its value as the run used it and its origin
// (datasheet, physics, the paper, or "fitted to …" and how).
void write_model_parameters(const std::string& dir, const ReproduceOptions& opt);

}  // namespace pmc::experiments
