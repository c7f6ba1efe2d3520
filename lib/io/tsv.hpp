#pragma once
// TSV tables as docs/FORMAT.md fixes them: one header row of column names on the first line,
// tab-separated, no comment lines. A TsvFile is written like an OutputFile: under a temporary
// name in the final folder, renamed into place by commit(), removed if never committed.
#include <string>
#include <vector>

namespace gj::io {

// "fit.h5" -> "fit.tsv", "fit.h5" + ".curve" -> "fit.curve.tsv"; a name without .h5/.hdf5
// gets ".tsv" appended.
std::string tsv_beside(const std::string& h5_path, const std::string& suffix = "");

// A number as a TSV cell: shortest round-trip form ("nan", "inf" for non-finite values).
std::string cell(double x);

// The whole table as text (header + rows, each row as many cells as the header).
std::string tsv_text(const std::vector<std::string>& header,
                     const std::vector<std::vector<std::string>>& rows);

class TsvFile {
 public:
  TsvFile(std::string final_path, const std::vector<std::string>& header,
          const std::vector<std::vector<std::string>>& rows);
  TsvFile(const TsvFile&) = delete;
  TsvFile& operator=(const TsvFile&) = delete;
  ~TsvFile();
  [[nodiscard]] const std::string& path() const { return final_; }
  void commit();

 private:
  std::string final_;
  std::string temp_;
  bool committed_ = false;
};

}  // namespace gj::io
