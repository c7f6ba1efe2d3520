#include "io/h5.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/error.hpp"
#include "io/atomic.hpp"

namespace gj::h5 {

bool Handle::reset() noexcept {
  bool ok = true;
  if (id_ >= 0 && H5Iis_valid(id_) > 0) {
    herr_t r = 0;
    switch (H5Iget_type(id_)) {
      case H5I_FILE: r = H5Fclose(id_); break;
      case H5I_GROUP: r = H5Gclose(id_); break;
      case H5I_DATASET: r = H5Dclose(id_); break;
      case H5I_DATASPACE: r = H5Sclose(id_); break;
      case H5I_DATATYPE: r = H5Tclose(id_); break;
      case H5I_ATTR: r = H5Aclose(id_); break;
      case H5I_GENPROP_LST: r = H5Pclose(id_); break;
      default: r = H5Idec_ref(id_); break;
    }
    ok = r >= 0;
  }
  id_ = H5I_INVALID_HID;
  return ok;
}

namespace {
// HDF5 1.10 closes what is still open at exit (H5_term_library, from atexit). After a close that
// failed because the disk was full, that second close crashes (H5F__close_cb, SIGSEGV) and a
// tool that had reported the error and cleaned up dies with a signal. Every handle here is RAII
// and closed before exit, so the library's exit handler is not installed at all; this must run
// before the first HDF5 call, hence at static initialisation.
[[maybe_unused]] const bool kNoExitHandler = H5dont_atexit() >= 0;
}  // namespace

void quiet() {
  // Per thread: a thread-safe HDF5 (Debian's) keeps an error stack and its printer per thread.
  thread_local const bool done = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)done;
}

std::string error_reason() {
  struct Walk {
    std::string system, innermost;
  } w;
  auto visit = [](unsigned, const H5E_error2_t* e, void* data) -> herr_t {
    auto& out = *static_cast<Walk*>(data);
    const std::string desc = e->desc ? e->desc : "";
    // The sec2 driver's "file write failed: ..., errno = 27, error message = 'File too large', ..."
    const std::string key = "error message = '";
    if (const auto at = desc.find(key); at != std::string::npos && out.system.empty()) {
      const auto end = desc.find('\'', at + key.size());
      out.system = desc.substr(at + key.size(), end == std::string::npos ? std::string::npos : end - at - key.size());
    }
    if (out.innermost.empty() && !desc.empty()) out.innermost = desc;
    return 0;
  };
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, visit, &w);
  return w.system.empty() ? w.innermost.substr(0, 200) : w.system;
}

namespace {
// " (disk full?): REASON" for a failed write.
std::string write_failure() {
  const std::string r = error_reason();
  return r.empty() ? std::string(" (disk full?)") : ": " + r;
}
}  // namespace

std::string where(hid_t loc, const std::string& name) {
  char file[4096] = "?";
  char obj[4096] = "";
  H5Fget_name(loc, file, sizeof file);
  H5Iget_name(loc, obj, sizeof obj);
  std::string path = obj;
  if (!name.empty()) {
    if (path.empty() || path.back() != '/') path += '/';
    path += name;
  }
  return fmt::format("{}:{}", io::final_name(file), path.empty() ? "/" : path);
}

bool exists(hid_t loc, const std::string& path) {
  std::string partial;
  std::size_t start = 0;
  if (!path.empty() && path[0] == '/') {
    partial = "/";
    start = 1;
  }
  while (start <= path.size()) {
    std::size_t end = path.find('/', start);
    if (end == std::string::npos) end = path.size();
    if (end > start) {
      if (!partial.empty() && partial.back() != '/') partial += '/';
      partial += path.substr(start, end - start);
      if (H5Lexists(loc, partial.c_str(), H5P_DEFAULT) <= 0) return false;
      if (H5Oexists_by_name(loc, partial.c_str(), H5P_DEFAULT) <= 0) return false;
    }
    start = end + 1;
  }
  return true;
}

Handle open_group(hid_t loc, const std::string& path) {
  if (!exists(loc, path)) fail("{}: missing group", where(loc, path));
  Handle g(H5Gopen2(loc, path.c_str(), H5P_DEFAULT));
  if (!g.valid()) fail("{}: not a group", where(loc, path));
  return g;
}

Handle create_group(hid_t loc, const std::string& path) {
  Handle lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl, 1);
  // Attributes stay in the object header (compact) however many a group has: HDF5 1.10.8
  // crashes in H5Ocopy (H5T__conv_vlen) copying dense-stored string attributes, as a
  // /parameters/<tool> group of more than 8 attributes would be in the 1.8 file format.
  Handle gcpl(H5Pcreate(H5P_GROUP_CREATE));
  H5Pset_attr_phase_change(gcpl, 4096, 4096);
  Handle g(H5Gcreate2(loc, path.c_str(), lcpl, gcpl, H5P_DEFAULT));
  if (!g.valid()) {
    const std::string why = write_failure();
    fail("{}: cannot create group{}", where(loc, path), why);
  }
  return g;
}

Handle require_group(hid_t loc, const std::string& path) {
  return exists(loc, path) ? open_group(loc, path) : create_group(loc, path);
}

Handle open_dataset(hid_t loc, const std::string& path) {
  if (!exists(loc, path)) fail("{}: missing dataset", where(loc, path));
  H5O_info_t info;
  if (H5Oget_info_by_name2(loc, path.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT) < 0 ||
      info.type != H5O_TYPE_DATASET)
    fail("{}: not a dataset", where(loc, path));
  Handle d(H5Dopen2(loc, path.c_str(), H5P_DEFAULT));
  if (!d.valid()) fail("{}: cannot open dataset", where(loc, path));
  return d;
}

namespace {
void check_attributes(hid_t obj, const std::string& what) {
  H5O_info_t info;
  if (H5Oget_info2(obj, &info, H5O_INFO_NUM_ATTRS) < 0) fail("{}: cannot read its attributes", what);
  for (hsize_t i = 0; i < info.num_attrs; ++i) {
    Handle a(H5Aopen_by_idx(obj, ".", H5_INDEX_NAME, H5_ITER_INC, i, H5P_DEFAULT, H5P_DEFAULT));
    Handle type(a.valid() ? H5Aget_type(a) : H5I_INVALID_HID);
    Handle space(a.valid() ? H5Aget_space(a) : H5I_INVALID_HID);
    const hssize_t n = space.valid() ? H5Sget_simple_extent_npoints(space) : -1;
    const std::size_t size = type.valid() ? H5Tget_size(type) : 0;
    if (n < 0 || size == 0 || static_cast<double>(n) * static_cast<double>(size) > 1e8)
      fail("{}: attribute {} is damaged", what, i);
    if (n == 0) continue;
    if (H5Tis_variable_str(type) > 0) {  // read as C strings, then freed
      Handle mt(H5Tcopy(H5T_C_S1));
      H5Tset_size(mt, H5T_VARIABLE);
      H5Tset_cset(mt, H5Tget_cset(type));  // HDF5 converts no ASCII <-> UTF-8
      std::vector<char*> p(static_cast<std::size_t>(n), nullptr);
      const bool ok = H5Aread(a, mt, p.data()) >= 0;
      for (char* c : p) H5free_memory(c);
      if (!ok) fail("{}: attribute {} is unreadable", what, i);
    } else if (H5Tdetect_class(type, H5T_VLEN) <= 0) {  // read as stored (no conversion)
      std::vector<unsigned char> buf(static_cast<std::size_t>(n) * size);
      if (H5Aread(a, type, buf.data()) < 0) fail("{}: attribute {} is unreadable", what, i);
    }
  }
}

// Reads the hyperslab [start, start + count) of a dataset as stored (no conversion).
void read_block(hid_t d, hid_t fspace, const Dims& start, const Dims& count, hid_t type,
                std::vector<unsigned char>& buf, const std::string& what) {
  hsize_t n = H5Tget_size(type);
  for (auto c : count) n *= c;
  if (n == 0) return;
  buf.resize(n);
  H5Sselect_hyperslab(fspace, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  Handle mspace(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr));
  if (H5Dread(d, type, mspace, fspace, H5P_DEFAULT, buf.data()) < 0)
    fail("{}: unreadable at row {}", what, start.empty() ? 0 : start[0]);
}

void check_dataset(hid_t d, const std::string& what) {
  Handle type(H5Dget_type(d));
  Handle space(H5Dget_space(d));
  Handle dcpl(H5Dget_create_plist(d));
  const int rank = H5Sget_simple_extent_ndims(space);
  if (!type.valid() || !space.valid() || !dcpl.valid() || rank < 0) fail("{}: damaged dataset", what);
  const std::size_t size = H5Tget_size(type);
  if (size == 0) fail("{}: damaged datatype", what);
  if (H5Tdetect_class(type, H5T_VLEN) > 0 || H5Tis_variable_str(type) > 0) return;  // not ours
  std::vector<unsigned char> buf;
  if (rank == 0) {
    if (H5Sget_simple_extent_type(space) == H5S_NULL) return;
    buf.resize(size);
    if (H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0) fail("{}: unreadable", what);
    return;
  }
  Dims dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  for (auto x : dims)
    if (x == 0) return;
  if (H5Pget_layout(dcpl) == H5D_CHUNKED) {
    // Only the chunks the file holds (a damaged extent may claim 2^40 rows of fill values).
    Dims chunk(dims.size());
    if (H5Pget_chunk(dcpl, rank, chunk.data()) != rank) fail("{}: damaged chunk layout", what);
    hsize_t chunk_bytes = size;
    for (auto c : chunk) chunk_bytes *= c;
    if (chunk_bytes == 0 || chunk_bytes > (hsize_t{1} << 32)) fail("{}: damaged chunk layout", what);
    hsize_t chunks = 0;
    if (H5Dget_num_chunks(d, space, &chunks) < 0) fail("{}: damaged chunk index", what);
    Dims offset(dims.size()), count(dims.size());
    for (hsize_t k = 0; k < chunks; ++k) {
      if (H5Dget_chunk_info(d, space, k, offset.data(), nullptr, nullptr, nullptr) < 0)
        fail("{}: damaged chunk index", what);
      for (std::size_t i = 0; i < dims.size(); ++i) {
        if (offset[i] >= dims[i]) fail("{}: a chunk outside the dataset", what);
        count[i] = std::min(chunk[i], dims[i] - offset[i]);
      }
      read_block(d, space, offset, count, type, buf, what);
    }
    return;
  }
  if (H5Dget_storage_size(d) == 0) return;  // never written: fill values only
  // Contiguous or compact, stored whole: in blocks of about 1 MiB along the first axis.
  hsize_t row = size;
  for (std::size_t i = 1; i < dims.size(); ++i) row *= dims[i];
  const hsize_t rows = std::max<hsize_t>(1, (hsize_t{1} << 20) / row);
  Dims start(dims.size(), 0), count = dims;
  for (hsize_t r = 0; r < dims[0]; r += rows) {
    start[0] = r;
    count[0] = std::min(rows, dims[0] - r);
    read_block(d, space, start, count, type, buf, what);
  }
}
}  // namespace

void check_readable(hid_t loc, const std::string& path) {
  if (!exists(loc, path)) fail("{}: missing", where(loc, path));
  H5O_info_t info;
  if (H5Oget_info_by_name2(loc, path.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT) < 0)
    fail("{}: damaged object", where(loc, path));
  struct Walk {
    hid_t root;
    std::string base, error;
  } walk{loc, path, ""};
  auto visit = [](hid_t obj, const char* name, const H5O_info_t* oi, void* data) -> herr_t {
    auto& w = *static_cast<Walk*>(data);
    const std::string what = where(obj, name);
    try {
      Handle o(H5Oopen(obj, name, H5P_DEFAULT));
      if (!o.valid()) fail("{}: cannot open", what);
      check_attributes(o, what);
      if (oi->type == H5O_TYPE_DATASET) check_dataset(o, what);
    } catch (const InputError& e) {
      w.error = e.what();
      return -1;
    }
    return 0;
  };
  Handle top(H5Oopen(loc, path.c_str(), H5P_DEFAULT));
  if (!top.valid()) fail("{}: cannot open", where(loc, path));
  const herr_t r = H5Ovisit2(top, H5_INDEX_NAME, H5_ITER_INC, visit, &walk, H5O_INFO_BASIC);
  if (!walk.error.empty()) throw InputError(walk.error);
  if (r < 0) fail("{}: damaged (cannot walk the objects below it)", where(loc, path));
}

namespace {
// The absolute path of an open object ("" if it has none: an unlinked object).
std::string name_of(hid_t obj) {
  const ssize_t len = H5Iget_name(obj, nullptr, 0);
  if (len <= 0) return "";
  std::string name(static_cast<std::size_t>(len) + 1, '\0');
  H5Iget_name(obj, name.data(), name.size());
  name.resize(static_cast<std::size_t>(len));
  return name;
}

// The path an object reference names in the file of `loc`; "" for a NULL reference (address 0,
// which is never an object header).
std::string reference_target(hid_t loc, const hobj_ref_t& ref, const std::string& what) {
  hobj_ref_t null_ref;
  std::memset(&null_ref, 0, sizeof null_ref);
  if (std::memcmp(&ref, &null_ref, sizeof ref) == 0) return "";
  const ssize_t len = H5Rget_name(loc, H5R_OBJECT, &ref, nullptr, 0);
  if (len <= 0) fail("{}: an object reference that names no object of the file", what);
  std::string name(static_cast<std::size_t>(len) + 1, '\0');
  H5Rget_name(loc, H5R_OBJECT, &ref, name.data(), name.size());
  name.resize(static_cast<std::size_t>(len));
  return name;
}

// H5Ocopy to another file writes every object reference it copies as NULL (an address is only
// meaningful in its own file), and within a file it leaves them on the originals. So after a
// copy each object-reference attribute below the copy is rewritten to name, in the destination
// file, the object of the same path: the copy of the target where the target was copied with
// it, else the object at the target's own path, which must exist there by then (so the target
// is copied or written first). NULL references stay NULL.
void relink_references(hid_t src, const std::string& src_path, hid_t dst, const std::string& dst_path) {
  Handle top(H5Oopen(src, src_path.c_str(), H5P_DEFAULT));
  Handle dtop(H5Oopen(dst, dst_path.c_str(), H5P_DEFAULT));
  if (!top.valid() || !dtop.valid()) fail("{}: cannot open the copy {}", where(src, src_path), where(dst, dst_path));
  const std::string from = name_of(top), to = name_of(dtop);
  std::vector<std::string> objects;  // relative to top; "." is top itself
  auto collect = [](hid_t, const char* name, const H5O_info_t*, void* data) -> herr_t {
    static_cast<std::vector<std::string>*>(data)->emplace_back(name);
    return 0;
  };
  if (H5Ovisit2(top, H5_INDEX_NAME, H5_ITER_INC, collect, &objects, H5O_INFO_BASIC) < 0)
    fail("{}: damaged (cannot walk the objects below it)", where(src, src_path));
  for (const auto& rel : objects) {
    Handle so(H5Oopen(top, rel.c_str(), H5P_DEFAULT));
    H5O_info_t info;
    if (!so.valid() || H5Oget_info2(so, &info, H5O_INFO_NUM_ATTRS) < 0)
      fail("{}: damaged object", where(top, rel));
    Handle dobj;  // opened at the first reference attribute
    for (hsize_t i = 0; i < info.num_attrs; ++i) {
      Handle a(H5Aopen_by_idx(so, ".", H5_INDEX_NAME, H5_ITER_INC, i, H5P_DEFAULT, H5P_DEFAULT));
      Handle type(a.valid() ? H5Aget_type(a) : H5I_INVALID_HID);
      if (!type.valid() || H5Tget_class(type) != H5T_REFERENCE || H5Tequal(type, H5T_STD_REF_OBJ) <= 0) continue;
      char aname[1024] = "";
      H5Aget_name(a, sizeof aname, aname);
      const std::string what = fmt::format("{} attribute '{}'", where(so), aname);
      Handle space(H5Aget_space(a));
      const hssize_t n = H5Sget_simple_extent_npoints(space);
      if (n <= 0) continue;
      std::vector<hobj_ref_t> refs(static_cast<std::size_t>(n));
      if (H5Aread(a, H5T_STD_REF_OBJ, refs.data()) < 0) fail("{}: unreadable", what);
      for (auto& ref : refs) {
        std::string target = reference_target(so, ref, what);
        if (target.empty()) continue;  // NULL stays NULL
        if (from != "/" && (target == from || target.rfind(from + "/", 0) == 0))
          target = to + target.substr(from.size());
        if (!exists(dst, target))
          fail("{}: references {}, which is not in the file it is copied to", what, target);
        if (H5Rcreate(&ref, dst, target.c_str(), H5R_OBJECT, -1) < 0)
          fail("{}: cannot reference {}", where(dst, target), target);
      }
      if (!dobj.valid()) dobj = Handle(H5Oopen(dtop, rel.c_str(), H5P_DEFAULT));
      Handle da(dobj.valid() ? H5Aopen(dobj, aname, H5P_DEFAULT) : H5I_INVALID_HID);
      if (!da.valid() || H5Awrite(da, H5T_STD_REF_OBJ, refs.data()) < 0) {
        const std::string why = write_failure();
        fail("{}: cannot rewrite attribute '{}'{}", where(dtop, rel), aname, why);
      }
    }
  }
}
}  // namespace

void copy(hid_t src, const std::string& src_path, hid_t dst, const std::string& dst_path) {
  if (!exists(src, src_path)) fail("{}: missing", where(src, src_path));
  check_readable(src, src_path);
  Handle lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl, 1);
  if (H5Ocopy(src, src_path.c_str(), dst, dst_path.c_str(), H5P_DEFAULT, lcpl) < 0)
    fail("{}: cannot copy to {}", where(src, src_path), where(dst, dst_path));
  relink_references(src, src_path, dst, dst_path);
}

void flush(hid_t obj) {
  if (H5Fflush(obj, H5F_SCOPE_LOCAL) < 0) {
    const std::string why = write_failure();
    fail("{}: cannot flush{}", where(obj), why);
  }
}

// --- attributes -------------------------------------------------------------------------------
namespace {

Handle vlen_string_type() {
  Handle t(H5Tcopy(H5T_C_S1));
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return t;
}

void put_attr(hid_t obj, const std::string& name, hid_t filetype, hid_t memtype,
              const Dims& dims, const void* data) {
  if (H5Aexists(obj, name.c_str()) > 0) H5Adelete(obj, name.c_str());
  Handle space(dims.empty() ? H5Screate(H5S_SCALAR)
                            : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
  Handle a(H5Acreate2(obj, name.c_str(), filetype, space, H5P_DEFAULT, H5P_DEFAULT));
  if (!a.valid() || H5Awrite(a, memtype, data) < 0) {
    const std::string why = write_failure();
    fail("{}: cannot write attribute '{}'{}", where(obj), name, why);
  }
}

}  // namespace

void write_attr(hid_t obj, const std::string& name, const ParamValue& value) {
  if (const auto* i = std::get_if<std::int64_t>(&value)) {
    put_attr(obj, name, H5T_STD_I64LE, H5T_NATIVE_INT64, {}, i);
  } else if (const auto* x = std::get_if<double>(&value)) {
    put_attr(obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {}, x);
  } else if (const auto* s = std::get_if<std::string>(&value)) {
    Handle t = vlen_string_type();
    const char* p = s->c_str();
    put_attr(obj, name, t, t, {}, &p);
  } else if (const auto* v = std::get_if<std::vector<double>>(&value)) {
    put_attr(obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {v->size()}, v->data());
  }
}

void write_attr_ints(hid_t obj, const std::string& name, const std::vector<int>& values) {
  put_attr(obj, name, H5T_STD_I32LE, H5T_NATIVE_INT, {values.size()}, values.data());
}

void write_attr_strings(hid_t obj, const std::string& name,
                        const std::vector<std::string>& values) {
  std::vector<const char*> p;
  for (const auto& s : values) p.push_back(s.c_str());
  Handle t = vlen_string_type();
  put_attr(obj, name, t, t, {values.size()}, p.data());
}

void write_attr_reference(hid_t obj, const std::string& name, hid_t file, const std::string& target) {
  hobj_ref_t ref;
  if (H5Rcreate(&ref, file, target.c_str(), H5R_OBJECT, -1) < 0)
    fail("{}: cannot reference {}", where(obj), target);
  put_attr(obj, name, H5T_STD_REF_OBJ, H5T_STD_REF_OBJ, {}, &ref);
}

std::optional<std::string> read_attr_reference(hid_t obj, const std::string& name) {
  if (H5Aexists(obj, name.c_str()) <= 0) return std::nullopt;
  const std::string what = fmt::format("{} attribute '{}'", where(obj), name);
  Handle a(H5Aopen(obj, name.c_str(), H5P_DEFAULT));
  Handle type(a.valid() ? H5Aget_type(a) : H5I_INVALID_HID);
  Handle space(a.valid() ? H5Aget_space(a) : H5I_INVALID_HID);
  if (!type.valid() || !space.valid() || H5Tequal(type, H5T_STD_REF_OBJ) <= 0 ||
      H5Sget_simple_extent_npoints(space) != 1)
    fail("{}: not one object reference", what);
  hobj_ref_t ref;
  if (H5Aread(a, H5T_STD_REF_OBJ, &ref) < 0) fail("{}: unreadable", what);
  return reference_target(obj, ref, what);
}

std::optional<ParamValue> read_attr(hid_t obj, const std::string& name) {
  if (H5Aexists(obj, name.c_str()) <= 0) return std::nullopt;
  Handle a(H5Aopen(obj, name.c_str(), H5P_DEFAULT));
  Handle type(H5Aget_type(a));
  Handle space(H5Aget_space(a));
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  const int rank = H5Sget_simple_extent_ndims(space);
  if (n < 0 || rank < 0) fail("{}: cannot read attribute '{}'", where(obj), name);
  // A null dataspace (no value at all) reads as absent; an attribute of more than 2^20 values
  // is no parameter of ours.
  if (H5Sget_simple_extent_type(space) == H5S_NULL) return std::nullopt;
  if (n > (1 << 20)) fail("{}: attribute '{}' has {} values (not a parameter)", where(obj), name, n);
  switch (H5Tget_class(type)) {
    case H5T_INTEGER: {
      if (n == 1) {
        std::int64_t v = 0;
        if (H5Aread(a, H5T_NATIVE_INT64, &v) < 0) break;
        return ParamValue{v};
      }
      std::vector<std::int64_t> v(static_cast<std::size_t>(n));
      if (H5Aread(a, H5T_NATIVE_INT64, v.data()) < 0) break;
      return ParamValue{std::vector<double>(v.begin(), v.end())};
    }
    case H5T_FLOAT: {
      std::vector<double> v(static_cast<std::size_t>(n));
      if (H5Aread(a, H5T_NATIVE_DOUBLE, v.data()) < 0) break;
      if (rank == 0 && n == 1) return ParamValue{v[0]};
      return ParamValue{v};
    }
    case H5T_STRING: {
      if (n != 1) return std::nullopt;
      if (H5Tis_variable_str(type) > 0) {
        Handle mt = vlen_string_type();
        char* p = nullptr;
        if (H5Aread(a, mt, &p) < 0) break;
        std::string s = p ? p : "";
        H5free_memory(p);
        return ParamValue{s};
      }
      const std::size_t size = H5Tget_size(type);
      std::string s(size, '\0');
      Handle mt(H5Tcopy(H5T_C_S1));
      H5Tset_size(mt, size);
      if (H5Aread(a, mt, s.data()) < 0) break;
      s.resize(std::strlen(s.c_str()));
      return ParamValue{s};
    }
    default: return std::nullopt;
  }
  fail("{}: cannot read attribute '{}'", where(obj), name);
}

void write_attrs(hid_t obj, const Parameters& params) {
  for (const auto& [k, v] : params.entries()) write_attr(obj, k, v);
}

Parameters read_attrs(hid_t obj) {
  Parameters p;
  H5O_info_t info;
  if (H5Oget_info2(obj, &info, H5O_INFO_NUM_ATTRS) < 0) fail("{}: cannot list attributes", where(obj));
  for (hsize_t i = 0; i < info.num_attrs; ++i) {
    char name[1024];
    if (H5Aget_name_by_idx(obj, ".", H5_INDEX_CRT_ORDER, H5_ITER_INC, i, name, sizeof name,
                           H5P_DEFAULT) < 0 &&
        H5Aget_name_by_idx(obj, ".", H5_INDEX_NAME, H5_ITER_INC, i, name, sizeof name,
                           H5P_DEFAULT) < 0)
      continue;
    if (auto v = read_attr(obj, name)) p.set(name, *v);
  }
  return p;
}

// --- datasets ---------------------------------------------------------------------------------
template <> hid_t native_type<double>() { return H5T_NATIVE_DOUBLE; }
template <> hid_t native_type<float>() { return H5T_NATIVE_FLOAT; }
template <> hid_t native_type<std::int64_t>() { return H5T_NATIVE_INT64; }
template <> hid_t native_type<std::int32_t>() { return H5T_NATIVE_INT32; }
template <> hid_t native_type<std::int8_t>() { return H5T_NATIVE_INT8; }

namespace {

hid_t file_type(Storage s) {
  switch (s) {
    case Storage::f64: return H5T_IEEE_F64LE;
    case Storage::f32: return H5T_IEEE_F32LE;
    case Storage::i64: return H5T_STD_I64LE;
    case Storage::i8: return H5T_STD_I8LE;
  }
  return H5T_IEEE_F64LE;
}

hsize_t product(const Dims& d) {
  hsize_t n = 1;
  for (auto x : d) n *= x;
  return n;
}

Handle chunked_plist(const Dims& chunk, bool compress) {
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE));
  H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data());
  if (compress) {
    H5Pset_shuffle(dcpl);
    H5Pset_deflate(dcpl, 1);
  }
  return dcpl;
}

}  // namespace

template <typename T>
void write_dataset(hid_t loc, const std::string& name, const T* data, const Dims& dims,
                   DatasetOptions opt) {
  Handle space(dims.empty() ? H5Screate(H5S_SCALAR)
                            : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE));
  const hsize_t n = product(dims);
  if (opt.compress && !dims.empty() && n >= 64) {
    // Chunks of about 64k elements along the first axis.
    Dims chunk = dims;
    const hsize_t row = n / std::max<hsize_t>(dims[0], 1);
    chunk[0] = std::clamp<hsize_t>(65536 / std::max<hsize_t>(row, 1), 1, std::max<hsize_t>(dims[0], 1));
    dcpl = chunked_plist(chunk, true);
  }
  Handle lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl, 1);
  Handle d(H5Dcreate2(loc, name.c_str(), file_type(opt.storage), space, lcpl, dcpl, H5P_DEFAULT));
  if (!d.valid()) {
    const std::string why = write_failure();
    fail("{}: cannot create dataset{}", where(loc, name), why);
  }
  if (n > 0 && H5Dwrite(d, native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
    const std::string why = write_failure();
    fail("{}: cannot write dataset{}", where(loc, name), why);
  }
}

Dims dataset_dims(hid_t dset) {
  Handle space(H5Dget_space(dset));
  const int rank = H5Sget_simple_extent_ndims(space);
  Dims dims(static_cast<std::size_t>(std::max(rank, 0)));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  return dims;
}

namespace {
template <typename T>
void check_class(hid_t dset, const std::string& what) {
  Handle type(H5Dget_type(dset));
  const H5T_class_t cls = H5Tget_class(type);
  constexpr bool want_float = std::is_floating_point_v<T>;
  if (want_float && cls != H5T_FLOAT && cls != H5T_INTEGER)
    fail("{}: expected a numeric dataset", what);
  if (!want_float && cls != H5T_INTEGER) fail("{}: expected an integer dataset", what);
}
}  // namespace

template <typename T>
std::vector<T> read_dataset(hid_t loc, const std::string& name, Dims* dims_out) {
  Handle d = open_dataset(loc, name);
  check_class<T>(d, where(loc, name));
  const Dims dims = dataset_dims(d);
  std::vector<T> out(product(dims));
  if (!out.empty() && H5Dread(d, native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    fail("{}: cannot read dataset", where(loc, name));
  if (dims_out) *dims_out = dims;
  return out;
}

template <typename T>
void read_rows(hid_t dset, hsize_t first, hsize_t count, T* out) {
  check_class<T>(dset, where(dset));
  const Dims dims = dataset_dims(dset);
  if (dims.empty() || first + count > dims[0]) fail("{}: row {} out of range", where(dset), first);
  Handle fspace(H5Dget_space(dset));
  Dims start(dims.size(), 0), cnt = dims;
  start[0] = first;
  cnt[0] = count;
  H5Sselect_hyperslab(fspace, H5S_SELECT_SET, start.data(), nullptr, cnt.data(), nullptr);
  Handle mspace(H5Screate_simple(static_cast<int>(cnt.size()), cnt.data(), nullptr));
  if (product(cnt) > 0 && H5Dread(dset, native_type<T>(), mspace, fspace, H5P_DEFAULT, out) < 0)
    fail("{}: cannot read rows", where(dset));
}

#define GJ_INSTANTIATE(T)                                                                        \
  template void write_dataset<T>(hid_t, const std::string&, const T*, const Dims&, DatasetOptions); \
  template std::vector<T> read_dataset<T>(hid_t, const std::string&, Dims*);                     \
  template void read_rows<T>(hid_t, hsize_t, hsize_t, T*);
GJ_INSTANTIATE(double)
GJ_INSTANTIATE(float)
GJ_INSTANTIATE(std::int64_t)
GJ_INSTANTIATE(std::int32_t)
GJ_INSTANTIATE(std::int8_t)
#undef GJ_INSTANTIATE

Appendable::Appendable(hid_t loc, const std::string& name, Dims row_dims, Storage storage,
                       hid_t memtype, bool compress, hsize_t rows_per_chunk)
    : row_dims_(std::move(row_dims)), memtype_(memtype) {
  row_elems_ = product(row_dims_);
  Dims dims{0}, maxdims{H5S_UNLIMITED}, chunk{rows_per_chunk};
  for (auto x : row_dims_) {
    dims.push_back(x);
    maxdims.push_back(x);
    chunk.push_back(std::max<hsize_t>(x, 1));
  }
  Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), maxdims.data()));
  Handle dcpl = chunked_plist(chunk, compress && row_elems_ >= 64);
  dset_ = Handle(H5Dcreate2(loc, name.c_str(), file_type(storage), space, H5P_DEFAULT, dcpl,
                            H5P_DEFAULT));
  if (!dset_.valid()) {
    const std::string why = write_failure();
    fail("{}: cannot create dataset{}", where(loc, name), why);
  }
}

Appendable Appendable::open(hid_t loc, const std::string& name, hid_t memtype) {
  Appendable a;
  a.dset_ = open_dataset(loc, name);
  const Dims dims = dataset_dims(a.dset_);
  if (dims.empty()) fail("{}: not an appendable dataset", where(loc, name));
  a.rows_ = dims[0];
  a.row_dims_.assign(dims.begin() + 1, dims.end());
  a.row_elems_ = product(a.row_dims_);
  a.memtype_ = memtype;
  return a;
}

void Appendable::append(const void* row) {
  Dims dims{rows_ + 1};
  dims.insert(dims.end(), row_dims_.begin(), row_dims_.end());
  if (H5Dset_extent(dset_, dims.data()) < 0) {
    const std::string why = write_failure();
    fail("{}: cannot extend dataset{}", where(dset_), why);
  }
  Handle fspace(H5Dget_space(dset_));
  Dims start(dims.size(), 0), count = dims;
  start[0] = rows_;
  count[0] = 1;
  H5Sselect_hyperslab(fspace, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  Handle mspace(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr));
  if (row_elems_ > 0 && H5Dwrite(dset_, memtype_, mspace, fspace, H5P_DEFAULT, row) < 0) {
    const std::string why = write_failure();
    fail("{}: cannot write{}", where(dset_), why);
  }
  ++rows_;
}

}  // namespace gj::h5
