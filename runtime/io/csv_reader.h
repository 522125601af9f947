#pragma once
// The streaming numeric CSV reader behind ParseCsv/ReadCsvFile (csv_table.h), for logs too
// large to hold: the bytes arrive in large reads (plain, gzip or zstd, chosen by content, so a
// '.csv.gz' or '.csv.zst' is read directly), rows are parsed block by block into a reused
// row-major buffer (no per-cell allocation; numbers by fast_float, std::from_chars for the
// rare cases where the two could disagree), and memory is bounded by the block size and the
// longest line. The contract (header, comments, ColumnSpec checks, "file:line:column: "
// errors) is exactly csv_table.h's; ParseCsv is this reader plus column storage.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/io/csv_table.h"

namespace flt {

// A sequence of bytes: a file (decompressed when it is gzip or zstd) or memory.
class ByteSource {
 public:
  virtual ~ByteSource() = default;
  // Up to n bytes into buf: the count, 0 at the end, -1 on error (*error set).
  virtual long Read(char* buf, size_t n, std::string* error) = 0;
  // Bytes of the underlying file consumed so far (compressed bytes for a compressed file).
  virtual uint64_t consumed() const = 0;
};
// *file_size: the file's size on disk (0 when unknown). Compression is recognised by the
// magic bytes (gzip 1f 8b, zstd 28 b5 2f fd), whatever the name.
std::unique_ptr<ByteSource> OpenByteSource(const std::string& path, uint64_t* file_size, std::string* error);
std::unique_ptr<ByteSource> MemoryByteSource(std::string_view text);  // no copy: text must outlive it

// Rows in row-major order: value(r, c) for every column of the header (NaN: empty, or a cell
// of a column found to hold text).
struct CsvRowBlock {
  size_t ncols = 0;
  std::vector<double> values;
  std::vector<int> lines;  // 1-based source line of each row
  uint64_t bytes = 0;      // source bytes consumed when the block was read (for progress)
  size_t rows() const { return lines.size(); }
  const double* row(size_t r) const { return values.data() + r * ncols; }
};

class CsvReader {
 public:
  CsvReader(std::unique_ptr<ByteSource> src, std::string source, size_t buffer_bytes = size_t{4} << 20);
  ~CsvReader();
  CsvReader(const CsvReader&) = delete;
  CsvReader& operator=(const CsvReader&) = delete;

  // Reads up to and including the header line (and the comments before it), classifies the
  // columns. Errors: empty file, empty or duplicate column names.
  bool ReadHeader(const ColumnClassifier& classify, std::string* error);
  // Parses up to max_rows rows into *block (replacing its rows); 0 rows: the end.
  bool ReadBlock(size_t max_rows, CsvRowBlock* block, std::string* error);

  const std::string& source() const { return source_; }
  const std::vector<std::string>& names() const { return names_; }
  const std::vector<ColumnSpec>& specs() const { return specs_; }
  // Auxiliary columns found (so far) to hold a non-numeric cell; ParseCsv drops them.
  const std::vector<bool>& text_columns() const { return is_text_; }
  const std::vector<std::string>& comments() const { return comments_; }  // '#' lines so far
  uint64_t rows_read() const { return rows_; }
  uint64_t bytes_consumed() const { return src_->consumed(); }

 private:
  bool NextLine(std::string_view* line, std::string* error);  // false at the end or on error
  bool Fill(std::string* error);  // compacts, grows when full, reads more
  bool ParseRow(std::string_view line, int line_no, std::vector<bool>& is_text, double* out, std::string* error) const;
  std::string Where(int line_no, size_t col) const;
  friend struct CsvChunk;
  friend bool ForEachCsvBlock(CsvReader*, size_t, int, const std::function<bool(const CsvRowBlock&, std::string*)>&,
                              std::string*);
  // Parallel parse: the next bytes ending at a line end (empty at the end), and the rows of
  // such a chunk, numbered from line first_line + 1 (is_text: the text columns so far).
  bool ReadChunk(size_t want, std::string* out, std::string* error);
  bool ParseChunk(std::string_view chunk, int first_line, std::vector<bool>* is_text, CsvRowBlock* block,
                  std::vector<std::string>* comments, int* lines, std::string* error) const;

  std::unique_ptr<ByteSource> src_;
  std::string source_;
  std::vector<char> buf_;
  size_t pos_ = 0, end_ = 0;
  bool eof_ = false, bom_checked_ = false;
  int line_no_ = 0;
  uint64_t rows_ = 0;
  std::vector<std::string> names_, comments_;
  std::vector<ColumnSpec> specs_;
  std::vector<bool> is_text_;
};

// The whole table through a reader (ParseCsv and ReadCsvFile are this).
bool ReadCsv(CsvReader* reader, const ColumnClassifier& classify, CsvTable* out, std::string* error);

// Reads every block of *reader and hands it to `consume`, in file order, on this thread.
// threads == 1: the parse runs here too; threads > 1: that many workers parse chunks of about
// 512 kB in parallel while this thread reads ahead and consumes (rows, comments, text columns
// and errors are exactly the sequential reader's). Stops at the first error; `consume`
// returns false with *error set to stop.
bool ForEachCsvBlock(CsvReader* reader, size_t block_rows, int threads,
                     const std::function<bool(const CsvRowBlock&, std::string*)>& consume, std::string* error);

}  // namespace flt
