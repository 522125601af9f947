#include "runtime/io/csv_reader.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <fast_float/fast_float.h>
#include <limits>
#include <mutex>
#include <thread>
#include <unordered_map>

namespace flt {

namespace {

class FdSource : public ByteSource {
 public:
  FdSource(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  ~FdSource() override { ::close(fd_); }
  long Read(char* buf, size_t n, std::string* error) override {
    for (;;) {
      const ssize_t got = ::read(fd_, buf, n);
      if (got >= 0) {
        consumed_ += static_cast<uint64_t>(got);
        return static_cast<long>(got);
      }
      if (errno == EINTR) continue;
      *error = path_ + ": cannot read: " + std::strerror(errno);
      return -1;
    }
  }
  uint64_t consumed() const override { return consumed_; }
  const std::string& path() const { return path_; }

 private:
  int fd_;
  std::string path_;
  uint64_t consumed_ = 0;
};

class MemorySource : public ByteSource {
 public:
  explicit MemorySource(std::string_view t) : t_(t) {}
  long Read(char* buf, size_t n, std::string*) override {
    n = std::min(n, t_.size() - pos_);
    std::memcpy(buf, t_.data() + pos_, n);
    pos_ += n;
    return static_cast<long>(n);
  }
  uint64_t consumed() const override { return pos_; }

 private:
  std::string_view t_;
  size_t pos_ = 0;
};

// Compressed input: `in_` holds bytes read from the file, not yet decompressed.
class CompressedSource : public ByteSource {
 public:
  // prefix: the first bytes of the file, already read (the magic number).
  CompressedSource(std::unique_ptr<FdSource> file, std::string_view prefix)
      : file_(std::move(file)), in_(size_t{1} << 20) {
    std::memcpy(in_.data(), prefix.data(), prefix.size());
    in_end_ = prefix.size();
  }
  uint64_t consumed() const override { return file_->consumed(); }

 protected:
  bool Refill(std::string* error) {  // false on error; in_end_ == 0 at the end of the file
    const long n = file_->Read(in_.data(), in_.size(), error);
    if (n < 0) return false;
    in_pos_ = 0;
    in_end_ = static_cast<size_t>(n);
    return true;
  }
  std::unique_ptr<FdSource> file_;
  std::vector<char> in_;
  size_t in_pos_ = 0, in_end_ = 0;
};

class GzipSource : public CompressedSource {
 public:
  GzipSource(std::unique_ptr<FdSource> f, std::string_view prefix) : CompressedSource(std::move(f), prefix) {
    std::memset(&z_, 0, sizeof z_);
    ok_ = inflateInit2(&z_, 15 + 32) == Z_OK;  // +32: gzip or zlib header
  }
  ~GzipSource() override { inflateEnd(&z_); }
  long Read(char* buf, size_t n, std::string* error) override {
    if (!ok_) {
      *error = file_->path() + ": cannot initialise zlib";
      return -1;
    }
    if (done_) return 0;
    z_.next_out = reinterpret_cast<Bytef*>(buf);
    z_.avail_out = static_cast<uInt>(std::min<size_t>(n, 1u << 30));
    while (z_.avail_out == static_cast<uInt>(std::min<size_t>(n, 1u << 30))) {
      if (in_pos_ == in_end_) {
        if (!Refill(error)) return -1;
        if (in_end_ == 0) {
          if (member_open_) {
            *error = file_->path() + ": truncated gzip stream (the file ends inside a compressed block)";
            return -1;
          }
          done_ = true;
          break;
        }
      }
      z_.next_in = reinterpret_cast<Bytef*>(in_.data() + in_pos_);
      z_.avail_in = static_cast<uInt>(in_end_ - in_pos_);
      member_open_ = true;
      const int r = inflate(&z_, Z_NO_FLUSH);
      in_pos_ = in_end_ - z_.avail_in;
      if (r == Z_STREAM_END) {
        member_open_ = false;
        inflateReset(&z_);  // concatenated gzip members (e.g. appended pieces) continue
      } else if (r != Z_OK && r != Z_BUF_ERROR) {
        *error = file_->path() + ": corrupt gzip data (" + (z_.msg ? z_.msg : "zlib error " + std::to_string(r)) +
                 ") after " + std::to_string(file_->consumed()) + " compressed bytes";
        return -1;
      }
    }
    return static_cast<long>(std::min<size_t>(n, 1u << 30) - z_.avail_out);
  }

 private:
  z_stream z_;
  bool ok_ = false, done_ = false, member_open_ = false;
};

class ZstdSource : public CompressedSource {
 public:
  ZstdSource(std::unique_ptr<FdSource> f, std::string_view prefix)
      : CompressedSource(std::move(f), prefix), d_(ZSTD_createDStream()) {
    if (d_) ZSTD_initDStream(d_);
  }
  ~ZstdSource() override { ZSTD_freeDStream(d_); }
  long Read(char* buf, size_t n, std::string* error) override {
    if (!d_) {
      *error = file_->path() + ": cannot initialise zstd";
      return -1;
    }
    ZSTD_outBuffer out{buf, n, 0};
    while (out.pos == 0) {
      if (in_pos_ == in_end_) {
        if (!Refill(error)) return -1;
        if (in_end_ == 0) {
          if (pending_ != 0) {
            *error = file_->path() + ": truncated zstd stream (the file ends inside a frame)";
            return -1;
          }
          return 0;
        }
      }
      ZSTD_inBuffer in{in_.data(), in_end_, in_pos_};
      pending_ = ZSTD_decompressStream(d_, &out, &in);
      in_pos_ = in.pos;
      if (ZSTD_isError(pending_)) {
        *error = file_->path() + ": corrupt zstd data (" + ZSTD_getErrorName(pending_) + ") after " +
                 std::to_string(file_->consumed()) + " compressed bytes";
        return -1;
      }
    }
    return static_cast<long>(out.pos);
  }

 private:
  ZSTD_DStream* d_;
  size_t pending_ = 0;
};

// Reads back the first bytes so that the magic check does not lose them.
class PrefixSource : public ByteSource {
 public:
  PrefixSource(std::string prefix, std::unique_ptr<ByteSource> rest) : prefix_(std::move(prefix)), rest_(std::move(rest)) {}
  long Read(char* buf, size_t n, std::string* error) override {
    if (pos_ < prefix_.size()) {
      n = std::min(n, prefix_.size() - pos_);
      std::memcpy(buf, prefix_.data() + pos_, n);
      pos_ += n;
      return static_cast<long>(n);
    }
    return rest_->Read(buf, n, error);
  }
  uint64_t consumed() const override { return rest_->consumed(); }

 private:
  std::string prefix_;
  size_t pos_ = 0;
  std::unique_ptr<ByteSource> rest_;
};

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::string FormatValue(double v) {
  std::string s;
  AppendNumber(&s, v);
  return s;
}

// False for a blank line and for a comment (kept in *comments; it may follow blanks).
bool IsDataLine(std::string_view line, std::vector<std::string>* comments) {
  size_t i = 0;
  while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
  if (i == line.size() || (line[i] == '\r' && Trim(line).empty())) return false;
  if (line[i] != '#') return true;
  comments->emplace_back(Trim(Trim(line).substr(1)));
  return false;
}

// A number as std::from_chars reads it. fast_float first; anything but a normal finite value
// (zero, subnormal, out of range, inf, nan, malformed) is read again by std::from_chars, so
// the verdicts and messages are the library's.
inline std::from_chars_result ParseDouble(const char* b, const char* e, double* v) {
  const auto r = fast_float::from_chars(b, e, *v);
  if (r.ec == std::errc() && r.ptr == e && std::isnormal(*v)) return {r.ptr, r.ec};
  return std::from_chars(b, e, *v);
}

}  // namespace

std::unique_ptr<ByteSource> OpenByteSource(const std::string& path, uint64_t* file_size, std::string* error) {
  *file_size = 0;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    *error = path + ": cannot open: " + std::strerror(errno);
    return nullptr;
  }
  struct stat st;
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode)) *file_size = static_cast<uint64_t>(st.st_size);
#ifdef POSIX_FADV_SEQUENTIAL
  ::posix_fadvise(fd, 0, 0, POSIX_FADV_SEQUENTIAL);
#endif
  auto file = std::make_unique<FdSource>(fd, path);
  char magic[4];
  size_t got = 0;
  while (got < sizeof magic) {
    const long n = file->Read(magic + got, sizeof magic - got, error);
    if (n < 0) return nullptr;
    if (n == 0) break;
    got += static_cast<size_t>(n);
  }
  const auto* m = reinterpret_cast<const unsigned char*>(magic);
  const std::string_view prefix(magic, got);
  if (got >= 2 && m[0] == 0x1f && m[1] == 0x8b) return std::make_unique<GzipSource>(std::move(file), prefix);
  if (got == 4 && m[0] == 0x28 && m[1] == 0xb5 && m[2] == 0x2f && m[3] == 0xfd)
    return std::make_unique<ZstdSource>(std::move(file), prefix);
  return std::make_unique<PrefixSource>(std::string(prefix), std::move(file));
}

std::unique_ptr<ByteSource> MemoryByteSource(std::string_view text) { return std::make_unique<MemorySource>(text); }

CsvReader::CsvReader(std::unique_ptr<ByteSource> src, std::string source, size_t buffer_bytes)
    : src_(std::move(src)), source_(std::move(source)), buf_(std::max<size_t>(buffer_bytes, 64)) {}
CsvReader::~CsvReader() = default;

std::string CsvReader::Where(int line_no, size_t col) const {
  return source_ + ":" + std::to_string(line_no) + ":" + std::to_string(col) + ": ";
}

bool CsvReader::NextLine(std::string_view* line, std::string* error) {
  for (;;) {
    const char* b = buf_.data() + pos_;
    const void* nl = pos_ < end_ ? std::memchr(b, '\n', end_ - pos_) : nullptr;
    if (nl || (eof_ && pos_ < end_)) {
      const char* e = nl ? static_cast<const char*>(nl) : buf_.data() + end_;
      *line = std::string_view(b, static_cast<size_t>(e - b));
      pos_ = static_cast<size_t>(e - buf_.data()) + (nl ? 1 : 0);
      ++line_no_;
      if (!bom_checked_) {
        bom_checked_ = true;
        if (line->size() >= 3 && static_cast<unsigned char>((*line)[0]) == 0xEF &&
            static_cast<unsigned char>((*line)[1]) == 0xBB && static_cast<unsigned char>((*line)[2]) == 0xBF)
          line->remove_prefix(3);
      }
      if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
      return true;
    }
    if (eof_) return false;
    if (!Fill(error)) {
      eof_ = true;
      end_ = pos_;
      return false;
    }
  }
}

bool CsvReader::Fill(std::string* error) {
  // Keep the partial line, grow the buffer when a single line fills it, read more.
  if (pos_ > 0) {
    std::memmove(buf_.data(), buf_.data() + pos_, end_ - pos_);
    end_ -= pos_;
    pos_ = 0;
  }
  if (end_ == buf_.size()) buf_.resize(buf_.size() * 2);
  const long n = src_->Read(buf_.data() + end_, buf_.size() - end_, error);
  if (n < 0) return false;
  if (n == 0) eof_ = true;
  end_ += static_cast<size_t>(n);
  return true;
}

bool CsvReader::ReadHeader(const ColumnClassifier& classify, std::string* error) {
  std::string_view line;
  error->clear();
  while (NextLine(&line, error)) {
    if (!IsDataLine(line, &comments_)) continue;
    std::unordered_map<std::string, size_t> seen;
    size_t start = 0;
    while (true) {
      size_t comma = line.find(',', start);
      std::string_view field = line.substr(start, comma == std::string_view::npos ? line.size() - start : comma - start);
      std::string name(Trim(field));
      if (name.empty()) {
        *error = Where(line_no_, start + 1) + "empty column name in the header (field " + std::to_string(names_.size() + 1) + ")";
        return false;
      }
      auto [it, inserted] = seen.emplace(name, names_.size());
      if (!inserted) {
        *error = Where(line_no_, start + 1) + "duplicate column name '" + name + "' (fields " + std::to_string(it->second + 1) +
                 " and " + std::to_string(names_.size() + 1) + ")";
        return false;
      }
      names_.push_back(name);
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    for (const auto& n : names_) specs_.push_back(classify(n));
    is_text_.assign(names_.size(), false);
    return true;
  }
  if (error->empty()) *error = source_ + ": empty file: no header line";
  return false;
}

bool CsvReader::ParseRow(std::string_view line, int line_no, std::vector<bool>& is_text, double* out,
                         std::string* error) const {
  const size_t ncols = names_.size();
  const char* const base = line.data();
  const char* const lend = base + line.size();
  const char* p = base;
  size_t field = 0;
  for (;;) {
    // Fast path: a cell that is exactly a normal number within its range (no blanks, no
    // sign '+'). Anything else takes the general path below, which gives every verdict.
    if (field < ncols && !is_text[field]) {
      double v;
      const auto r = fast_float::from_chars(p, lend, v);
      if (r.ec == std::errc() && (r.ptr == lend || *r.ptr == ',') && std::isnormal(v) && v >= specs_[field].min &&
          v <= specs_[field].max) {
        out[field++] = v;
        if (r.ptr == lend) break;
        p = r.ptr + 1;
        continue;
      }
    }
    const char* comma = static_cast<const char*>(std::memchr(p, ',', static_cast<size_t>(lend - p)));
    const char* stop = comma ? comma : lend;
    const size_t start = static_cast<size_t>(p - base);
    if (field >= ncols) {
      size_t count = ncols + 1;
      for (const char* q = stop; q < lend; ++q) count += *q == ',';
      *error = Where(line_no, start + 1) + "wrong column count: " + std::to_string(count) + " fields, the header has " +
               std::to_string(ncols);
      return false;
    }
    const char* b = p;
    const char* e = stop;
    while (b < e && (*b == ' ' || *b == '\t')) ++b;
    while (e > b && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r')) --e;
    double v = std::numeric_limits<double>::quiet_NaN();
    if (b == e) {
      if (specs_[field].kind == ColumnSpec::kRequired) {
        *error = Where(line_no, b == stop ? start + 1 : static_cast<size_t>(b - base) + 1) + "empty cell in column '" + names_[field] +
                 "', where a number is required";
        return false;
      }
    } else if (!is_text[field]) {
      const ColumnSpec& spec = specs_[field];
      const char* nb = *b == '+' ? b + 1 : b;
      const auto res = ParseDouble(nb, e, &v);
      const size_t col = static_cast<size_t>(b - base) + 1;
      if (res.ec != std::errc() || res.ptr != e) {
        const std::string cell(b, e);
        if (res.ec == std::errc::result_out_of_range) {
          *error = Where(line_no, col) + "number out of range '" + cell + "' in column '" + names_[field] + "'";
          return false;
        }
        if (spec.kind != ColumnSpec::kAuxiliary) {
          *error = Where(line_no, col) + "non-numeric value '" + cell + "' in column '" + names_[field] + "'";
          return false;
        }
        is_text[field] = true;
        v = std::numeric_limits<double>::quiet_NaN();
      } else if (!std::isfinite(v)) {
        *error = Where(line_no, col) + (std::isnan(v) ? "NaN" : "Inf") + " in column '" + names_[field] +
                 "', where a finite number is required";
        return false;
      } else if (v < spec.min || v > spec.max) {
        *error = Where(line_no, col) + "value " + FormatValue(v) + " in column '" + names_[field] +
                 "' is outside its physical range [" + FormatValue(spec.min) + ", " + FormatValue(spec.max) + "]" +
                 (spec.unit.empty() ? "" : " " + spec.unit);
        return false;
      }
    }
    out[field] = v;
    ++field;
    if (!comma) break;
    p = comma + 1;
  }
  if (field != ncols) {
    *error = Where(line_no, line.size() + 1) + "wrong column count: " + std::to_string(field) + " fields, the header has " +
             std::to_string(ncols);
    return false;
  }
  return true;
}

bool CsvReader::ReadBlock(size_t max_rows, CsvRowBlock* block, std::string* error) {
  const size_t ncols = names_.size();
  block->ncols = ncols;
  block->lines.clear();
  block->values.clear();  // grows with the rows read (its capacity stays for the next block)
  error->clear();
  std::string_view line;
  size_t r = 0;
  while (r < max_rows && NextLine(&line, error)) {
    if (!IsDataLine(line, &comments_)) continue;
    block->values.resize((r + 1) * ncols);
    if (!ParseRow(line, line_no_, is_text_, block->values.data() + r * ncols, error)) return false;
    block->lines.push_back(line_no_);
    ++r;
  }
  if (!error->empty()) return false;
  block->bytes = src_->consumed();
  rows_ += r;
  return true;
}

bool CsvReader::ReadChunk(size_t want, std::string* out, std::string* error) {
  out->clear();
  for (;;) {
    if (eof_ || end_ - pos_ >= want) {
      if (eof_) {
        out->assign(buf_.data() + pos_, end_ - pos_);
        pos_ = end_;
        return true;
      }
      // The last line end within the first `want` bytes (or after them, for a long line).
      const void* nl = memrchr(buf_.data() + pos_, '\n', want);
      if (!nl) nl = std::memchr(buf_.data() + pos_ + want, '\n', end_ - pos_ - want);
      if (nl) {
        const size_t e = static_cast<size_t>(static_cast<const char*>(nl) - buf_.data()) + 1;
        out->assign(buf_.data() + pos_, e - pos_);
        pos_ = e;
        return true;
      }
    }
    if (!Fill(error)) return false;
  }
}

bool CsvReader::ParseChunk(std::string_view chunk, int first_line, std::vector<bool>* is_text, CsvRowBlock* block,
                           std::vector<std::string>* comments, int* lines, std::string* error) const {
  const size_t ncols = names_.size();
  block->ncols = ncols;
  block->lines.clear();
  block->values.clear();
  int line_no = first_line;
  size_t pos = 0;
  while (pos < chunk.size()) {
    const void* nl = std::memchr(chunk.data() + pos, '\n', chunk.size() - pos);
    const size_t e = nl ? static_cast<size_t>(static_cast<const char*>(nl) - chunk.data()) : chunk.size();
    std::string_view line = chunk.substr(pos, e - pos);
    pos = e + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (!IsDataLine(line, comments)) continue;
    block->values.resize(block->values.size() + ncols);
    if (!ParseRow(line, line_no, *is_text, block->values.data() + block->values.size() - ncols, error)) return false;
    block->lines.push_back(line_no);
  }
  *lines = line_no - first_line;
  return true;
}

bool ForEachCsvBlock(CsvReader* reader, size_t block_rows, int threads,
                     const std::function<bool(const CsvRowBlock&, std::string*)>& consume, std::string* error) {
  if (threads <= 1) {
    CsvRowBlock b;
    for (;;) {
      if (!reader->ReadBlock(block_rows, &b, error)) return false;
      if (b.rows() == 0) return true;
      if (!consume(b, error)) return false;
    }
  }
  // Chunks of about 512 kB are cut at line ends here, parsed by `threads` workers, and handed to
  // `consume` in file order. A worker numbers its lines from the chunk's start; the order
  // fixes them up. Its view of which columns hold text may be stale (a column found to hold
  // text in an earlier chunk still being parsed), which only changes values of columns that
  // are dropped in the end; but a chunk that failed is parsed again, in order, so the error
  // reported is the one the sequential reader reports.
  struct Job {
    std::string bytes;
    CsvRowBlock block;
    std::vector<std::string> comments;
    std::vector<bool> text;
    int lines = 0;
    uint64_t consumed = 0;
    bool ok = true, done = false;
    std::string error;
  };
  const size_t kChunk = size_t{1} << 19, kInFlight = static_cast<size_t>(threads) + 2;
  std::mutex mu;
  std::condition_variable cv;
  std::deque<Job*> todo;
  bool quit = false;
  auto work = [&]() {
    for (;;) {
      Job* j;
      {
        std::unique_lock<std::mutex> l(mu);
        cv.wait(l, [&] { return quit || !todo.empty(); });
        if (todo.empty()) return;
        j = todo.front();
        todo.pop_front();
      }
      j->ok = reader->ParseChunk(j->bytes, 0, &j->text, &j->block, &j->comments, &j->lines, &j->error);
      std::lock_guard<std::mutex> l(mu);
      j->done = true;
      cv.notify_all();
    }
  };
  std::vector<std::thread> workers;
  for (int i = 0; i < threads; ++i) workers.emplace_back(work);
  std::deque<std::unique_ptr<Job>> flight;
  std::vector<std::unique_ptr<Job>> spare;
  bool at_end = false, ok = true;
  while (ok) {
    while (!at_end && flight.size() < kInFlight) {
      std::unique_ptr<Job> j;
      if (spare.empty()) {
        j = std::make_unique<Job>();
      } else {
        j = std::move(spare.back());
        spare.pop_back();
      }
      if (!reader->ReadChunk(kChunk, &j->bytes, error)) {
        ok = false;
        break;
      }
      if (j->bytes.empty()) {
        at_end = true;
        break;
      }
      j->consumed = reader->src_->consumed();
      j->text = reader->is_text_;
      j->comments.clear();
      j->ok = true;
      j->done = false;
      std::lock_guard<std::mutex> l(mu);
      todo.push_back(j.get());
      flight.push_back(std::move(j));
      cv.notify_all();
    }
    if (!ok || flight.empty()) break;
    Job* j = flight.front().get();
    {
      std::unique_lock<std::mutex> l(mu);
      cv.wait(l, [&] { return j->done; });
    }
    const int first = reader->line_no_;
    if (!j->ok) {  // again, in order, with the text columns as they are now
      std::vector<bool> text = reader->is_text_;
      j->comments.clear();
      if (!reader->ParseChunk(j->bytes, first, &text, &j->block, &j->comments, &j->lines, error)) {
        ok = false;
        break;
      }
      reader->is_text_ = text;
    } else {
      for (auto& line : j->block.lines) line += first;
      for (size_t c = 0; c < j->text.size(); ++c)
        if (j->text[c]) reader->is_text_[c] = true;
    }
    reader->line_no_ += j->lines;
    for (auto& c : j->comments) reader->comments_.push_back(std::move(c));
    reader->rows_ += j->block.rows();
    j->block.bytes = j->consumed;
    if (j->block.rows() > 0 && !consume(j->block, error)) ok = false;
    spare.push_back(std::move(flight.front()));
    flight.pop_front();
  }
  {
    std::lock_guard<std::mutex> l(mu);
    quit = true;
    todo.clear();
    cv.notify_all();
  }
  for (auto& w : workers) w.join();
  return ok;
}

}  // namespace flt
