#pragma once
// An allocator whose value-less construction leaves the element uninitialised: a
// std::vector<double, UninitAllocator<double>> grows by resize() or its size constructor without
// writing zeros (for arrays whose every element the caller writes before reading, or reads only
// where a flag says it was written). Construction from a value works as usual.
#include <memory>
#include <new>
#include <type_traits>
#include <utility>

namespace gj {

template <class T>
struct UninitAllocator : std::allocator<T> {
  static_assert(std::is_trivially_default_constructible_v<T>);
  template <class U>
  struct rebind {
    using other = UninitAllocator<U>;
  };
  UninitAllocator() = default;
  template <class U>
  UninitAllocator(const UninitAllocator<U>&) noexcept {}  // NOLINT: converting, as allocators are
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;  // default-initialisation: no value written
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

}  // namespace gj
