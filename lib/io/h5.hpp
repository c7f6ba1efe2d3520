#pragma once
// A small RAII layer over the HDF5 C API. All HDF5 calls of the project live in lib/io.
// Every failure throws gj::InputError with one line naming the file and the object at fault.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <hdf5.h>

#include "core/params.hpp"

namespace gj::h5 {

// HDF5's own types under the names the folders above io use (only lib/io spells HDF5's names:
// tests/cli/layers.sh): an object's identifier (file, group, dataset; a Handle owns one) and an
// extent or an index along one (a dataset's dimensions, a row, a frame).
using Id = hid_t;
using Size = hsize_t;

// Owns one HDF5 identifier (file, group, dataset, dataspace, type, property list, attribute).
class Handle {
 public:
  Handle() = default;
  explicit Handle(hid_t id) : id_(id) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(o.id_) { o.id_ = H5I_INVALID_HID; }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      o.id_ = H5I_INVALID_HID;
    }
    return *this;
  }
  ~Handle() { reset(); }
  // Closes; returns false if HDF5 reported an error while closing (for files: data not written).
  bool reset() noexcept;
  [[nodiscard]] hid_t id() const { return id_; }
  operator hid_t() const { return id_; }  // NOLINT: handles pass straight to the C API
  [[nodiscard]] bool valid() const { return id_ >= 0; }

 private:
  hid_t id_ = H5I_INVALID_HID;
};

// Silence HDF5's own error stack printing (we report our own one-line errors); once per thread
// that calls HDF5, since a thread-safe build keeps the setting per thread.
void quiet();

// Why the last HDF5 call failed, from its error stack, for messages: the system's words where a
// read or write of the file failed ("File too large", "No space left on device"), else HDF5's
// innermost description; "" if the stack is empty. Call it right after the failing call.
std::string error_reason();

// "file.h5:/path/to/object" for messages.
std::string where(hid_t loc, const std::string& name = "");

bool exists(hid_t loc, const std::string& path);  // path of links below loc, all must exist
Handle open_group(hid_t loc, const std::string& path);
Handle create_group(hid_t loc, const std::string& path);  // creates intermediate groups
Handle require_group(hid_t loc, const std::string& path);  // open or create
Handle open_dataset(hid_t loc, const std::string& path);
// Reads every object below loc/path (the object itself if a dataset): each dataset row by row,
// each attribute; throws InputError naming the first that fails. HDF5 1.10 crashes in H5Ocopy
// on some damaged files (a flipped byte in a chunk index, which has no checksum) where reading
// fails cleanly, so an input is checked this way before anything is copied from it.
void check_readable(hid_t loc, const std::string& path);
// Copies a group or dataset (with everything below it) to another location, possibly another file.
// Object-reference attributes keep naming the same path, now in the destination's file: the
// copied object where the target lies below what is copied, else the object at that path, which
// must exist in the destination first (InputError otherwise); NULL references stay NULL.
void copy(hid_t src, const std::string& src_path, hid_t dst, const std::string& dst_path);
// Flushes a file's buffers to disk.
void flush(hid_t obj);

// --- attributes -------------------------------------------------------------------------------
void write_attr(hid_t obj, const std::string& name, const ParamValue& value);
void write_attr_ints(hid_t obj, const std::string& name, const std::vector<int>& values);
void write_attr_strings(hid_t obj, const std::string& name, const std::vector<std::string>& values);
// An object-reference attribute (H5MD uses one for connectivity's particles_group).
void write_attr_reference(hid_t obj, const std::string& name, hid_t file, const std::string& target);
// The path an object-reference attribute names ("" for a NULL reference); nullopt if absent.
std::optional<std::string> read_attr_reference(hid_t obj, const std::string& name);
std::optional<ParamValue> read_attr(hid_t obj, const std::string& name);
void write_attrs(hid_t obj, const Parameters& params);
Parameters read_attrs(hid_t obj);

// --- datasets ---------------------------------------------------------------------------------
enum class Storage { f64, f32, i64, i8 };

template <typename T>
hid_t native_type();

struct DatasetOptions {
  Storage storage = Storage::f64;
  bool compress = true;  // shuffle + deflate, chunked
};

using Dims = std::vector<hsize_t>;

// Writes a whole dataset from row-major memory of type T.
template <typename T>
void write_dataset(hid_t loc, const std::string& name, const T* data, const Dims& dims,
                   DatasetOptions opt = {});

// Reads a whole dataset converted to T; checks the class (integer vs float) and the rank.
template <typename T>
std::vector<T> read_dataset(hid_t loc, const std::string& name, Dims* dims_out = nullptr);

Dims dataset_dims(hid_t dset);

// Reads one slab [first .. first+count) along axis 0 of a dataset of any rank.
template <typename T>
void read_rows(hid_t dset, hsize_t first, hsize_t count, T* out);

// A dataset that grows along its first axis: shape [rows][row_dims...], chunked one row each
// (or `rows_per_chunk`) so that frames stream to disk.
class Appendable {
 public:
  Appendable() = default;
  Appendable(hid_t loc, const std::string& name, Dims row_dims, Storage storage,
             hid_t memtype, bool compress, hsize_t rows_per_chunk = 1);
  // Reopens an existing appendable dataset (to continue it after a resume).
  static Appendable open(hid_t loc, const std::string& name, hid_t memtype);
  void append(const void* row);  // one row of memtype elements
  [[nodiscard]] hsize_t rows() const { return rows_; }

 private:
  Handle dset_;
  Dims row_dims_;
  hid_t memtype_ = H5I_INVALID_HID;
  hsize_t rows_ = 0;
  hsize_t row_elems_ = 1;
};

}  // namespace gj::h5
