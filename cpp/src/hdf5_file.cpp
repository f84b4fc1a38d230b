#include "fracsph/io/hdf5_file.hpp"

#include <hdf5.h>

#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace fracsph::h5 {
namespace {

[[noreturn]] void fail(const std::string& what, const std::string& path) {
  throw std::runtime_error("HDF5: " + what + " (file " + path + ")");
}

// HDF5 prints its own error stack by default; fracsph reports errors itself.
struct SilenceHdf5 {
  SilenceHdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
};
const SilenceHdf5 silence_once;

struct Handle {
  hid_t id;
  herr_t (*close)(hid_t);
  ~Handle() {
    if (id >= 0) close(id);
  }
};

hid_t ensure_parent_groups(hid_t file, const std::string& name) {
  std::size_t pos = 0;
  while ((pos = name.find('/', pos + 1)) != std::string::npos) {
    std::string g = name.substr(0, pos);
    if (H5Lexists(file, g.c_str(), H5P_DEFAULT) <= 0) {
      hid_t gid = H5Gcreate2(file, g.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      if (gid >= 0) H5Gclose(gid);
    }
  }
  return file;
}

template <class T>
void write_dataset(hid_t file, const std::string& path, const std::string& name, hid_t type, const T* data,
                   std::size_t rows, std::size_t cols) {
  ensure_parent_groups(file, name);
  hsize_t dims[2] = {rows, cols};
  Handle space{H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr), H5Sclose};
  Handle set{H5Dcreate2(file, name.c_str(), type, space.id, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose};
  if (set.id < 0) fail("cannot create dataset " + name, path);
  if (rows * cols > 0 && H5Dwrite(set.id, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    fail("cannot write dataset " + name, path);
}

template <class T>
std::vector<T> read_dataset(hid_t file, const std::string& path, const std::string& name, hid_t type, std::size_t& rows,
                            std::size_t& cols) {
  Handle set{H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose};
  if (set.id < 0) fail("missing dataset " + name, path);
  Handle space{H5Dget_space(set.id), H5Sclose};
  int nd = H5Sget_simple_extent_ndims(space.id);
  if (nd < 1 || nd > 2) fail("dataset " + name + " must be 1-D or 2-D", path);
  hsize_t dims[2] = {0, 1};
  H5Sget_simple_extent_dims(space.id, dims, nullptr);
  // Checked before allocating: a chunked dataset may declare 2^59 rows and store none, and
  // rows x cols may wrap. Particle indices are 32-bit (neighbour lists), so no file holds more.
  constexpr hsize_t kMaxRows = 0xFFFFFFFFu, kMaxCols = 64;
  if (dims[0] > kMaxRows || dims[1] > kMaxCols)
    fail("dataset " + name + " declares " + std::to_string(dims[0]) + " rows x " + std::to_string(dims[1]) +
             " columns: more than fracsph reads (at most " + std::to_string(kMaxRows) + " rows of at most " +
             std::to_string(kMaxCols) + " columns)",
         path);
  rows = dims[0];
  cols = nd == 2 ? dims[1] : 1;
  std::vector<T> out(rows * cols);
  if (!out.empty() && H5Dread(set.id, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    fail("cannot read dataset " + name, path);
  return out;
}

hid_t open_object(hid_t file, const std::string& object) { return H5Oopen(file, object.c_str(), H5P_DEFAULT); }

}  // namespace

File File::create(const std::string& path) {
  hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) fail("cannot create file", path);
  return File(id, path);
}

File File::open_read(const std::string& path) {
  hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) fail("cannot open file (missing, truncated or not HDF5)", path);
  return File(id, path);
}

File::~File() {
  if (id_ >= 0) H5Fclose(id_);
}

void File::group(const std::string& name) { ensure_parent_groups(id_, name + "/"); }

void File::write(const std::string& name, const std::vector<double>& data, std::size_t rows, std::size_t cols) {
  write_dataset(id_, path_, name, H5T_NATIVE_DOUBLE, data.data(), rows, cols);
}
void File::write(const std::string& name, const std::vector<std::uint64_t>& data) {
  write_dataset(id_, path_, name, H5T_NATIVE_UINT64, data.data(), data.size(), 1);
}
void File::write(const std::string& name, const std::vector<std::uint8_t>& data) {
  write_dataset(id_, path_, name, H5T_NATIVE_UINT8, data.data(), data.size(), 1);
}

void File::attribute(const std::string& object, const std::string& name, double v) {
  Handle obj{open_object(id_, object), H5Oclose};
  Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  Handle a{H5Acreate2(obj.id, name.c_str(), H5T_NATIVE_DOUBLE, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
  if (a.id < 0 || H5Awrite(a.id, H5T_NATIVE_DOUBLE, &v) < 0) fail("cannot write attribute " + name, path_);
}
void File::attribute(const std::string& object, const std::string& name, std::int64_t v) {
  Handle obj{open_object(id_, object), H5Oclose};
  Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  Handle a{H5Acreate2(obj.id, name.c_str(), H5T_NATIVE_INT64, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
  if (a.id < 0 || H5Awrite(a.id, H5T_NATIVE_INT64, &v) < 0) fail("cannot write attribute " + name, path_);
}
void File::attribute(const std::string& object, const std::string& name, const std::string& v) {
  // Variable-length UTF-8: h5py reads it back as str (a fixed-length string would come back as bytes).
  Handle obj{open_object(id_, object), H5Oclose};
  Handle type{H5Tcopy(H5T_C_S1), H5Tclose};
  H5Tset_size(type.id, H5T_VARIABLE);
  H5Tset_cset(type.id, H5T_CSET_UTF8);
  Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  Handle a{H5Acreate2(obj.id, name.c_str(), type.id, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
  const char* data = v.c_str();
  if (a.id < 0 || H5Awrite(a.id, type.id, &data) < 0) fail("cannot write attribute " + name, path_);
}

bool File::has(const std::string& name) const { return H5Lexists(id_, name.c_str(), H5P_DEFAULT) > 0; }

std::vector<double> File::read_double(const std::string& name, std::size_t& rows, std::size_t& cols) const {
  return read_dataset<double>(id_, path_, name, H5T_NATIVE_DOUBLE, rows, cols);
}
std::vector<std::uint64_t> File::read_u64(const std::string& name) const {
  std::size_t r, c;
  return read_dataset<std::uint64_t>(id_, path_, name, H5T_NATIVE_UINT64, r, c);
}
std::vector<std::uint8_t> File::read_u8(const std::string& name) const {
  std::size_t r, c;
  return read_dataset<std::uint8_t>(id_, path_, name, H5T_NATIVE_UINT8, r, c);
}

std::string File::read_string_attribute(const std::string& object, const std::string& name) const {
  Handle obj{open_object(id_, object), H5Oclose};
  Handle a{H5Aopen(obj.id, name.c_str(), H5P_DEFAULT), H5Aclose};
  if (a.id < 0) fail("missing attribute " + name, path_);
  Handle type{H5Aget_type(a.id), H5Tclose};
  if (H5Tis_variable_str(type.id) > 0) {
    // What fracsph writes: a variable-length string; HDF5 allocates it, we free it.
    Handle mem{H5Tcopy(H5T_C_S1), H5Tclose};
    H5Tset_size(mem.id, H5T_VARIABLE);
    H5Tset_cset(mem.id, H5Tget_cset(type.id));
    char* text = nullptr;
    if (H5Aread(a.id, mem.id, &text) < 0) fail("cannot read attribute " + name, path_);
    std::string out = text ? text : "";
    Handle space{H5Aget_space(a.id), H5Sclose};
    H5Dvlen_reclaim(mem.id, space.id, H5P_DEFAULT, &text);
    return out;
  }
  std::size_t n = H5Tget_size(type.id);  // fixed-length (files written by other tools)
  std::string out(n, '\0');
  Handle mem{H5Tcopy(H5T_C_S1), H5Tclose};
  H5Tset_size(mem.id, n);
  if (H5Aread(a.id, mem.id, out.data()) < 0) fail("cannot read attribute " + name, path_);
  while (!out.empty() && out.back() == '\0') out.pop_back();
  return out;
}

void write_atomically(const std::string& final_path, const std::function<void(File&)>& fill) {
  const std::string tmp = final_path + ".tmp";
  {
    File f = File::create(tmp);
    try {
      fill(f);
    } catch (...) {
      std::remove(tmp.c_str());
      throw;
    }
  }
  if (std::rename(tmp.c_str(), final_path.c_str()) != 0) fail("cannot rename into place", final_path);
}

void write_text_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error("cannot write " + tmp);
    f << text;
    if (!f.flush()) throw std::runtime_error("cannot write " + tmp);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw std::runtime_error("cannot rename " + tmp);
}

}  // namespace fracsph::h5
