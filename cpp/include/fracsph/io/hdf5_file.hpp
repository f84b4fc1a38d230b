#pragma once
// Thin RAII layer over the HDF5 C API: the only place fracsph talks to HDF5. Files are always
// written under "<name>.tmp" and renamed into place when complete (write_atomically), so no file
// under a final name is ever partial.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace fracsph::h5 {

class File {
public:
  static File create(const std::string& path);  // truncates
  static File open_read(const std::string& path);
  File(File&& o) noexcept : id_(o.id_) { o.id_ = -1; }
  File& operator=(File&&) = delete;
  ~File();
  std::int64_t id() const { return id_; }
  const std::string& path() const { return path_; }

  void write(const std::string& name, const std::vector<double>& data, std::size_t rows, std::size_t cols);
  void write(const std::string& name, const std::vector<std::uint64_t>& data);
  void write(const std::string& name, const std::vector<std::uint8_t>& data);
  void attribute(const std::string& object, const std::string& name, double v);
  void attribute(const std::string& object, const std::string& name, std::int64_t v);
  void attribute(const std::string& object, const std::string& name, const std::string& v);
  void group(const std::string& name);

  bool has(const std::string& name) const;
  /// Reads a dataset; rows/cols receive its shape (cols = 1 for 1-D).
  std::vector<double> read_double(const std::string& name, std::size_t& rows, std::size_t& cols) const;
  std::vector<std::uint64_t> read_u64(const std::string& name) const;
  std::vector<std::uint8_t> read_u8(const std::string& name) const;
  std::string read_string_attribute(const std::string& object, const std::string& name) const;

private:
  File(std::int64_t id, std::string path) : id_(id), path_(std::move(path)) {}
  std::int64_t id_ = -1;
  std::string path_;
};

/// Writes `final_path` via fill(file) on "<final_path>.tmp", then renames it into place.
void write_atomically(const std::string& final_path, const std::function<void(File&)>& fill);
/// Writes text to "<path>.tmp" and renames it into place.
void write_text_atomically(const std::string& path, const std::string& text);

}  // namespace fracsph::h5
