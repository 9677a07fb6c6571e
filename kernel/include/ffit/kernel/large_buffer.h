/// \file
/// An allocator for ffit's own arrays of millions of elements (a region's set-up, a point set's
/// tree): above 4 MB it asks the system for transparent huge pages (`madvise(MADV_HUGEPAGE)`,
/// where the system grants them on request, as Debian's default `madvise` mode does), so that
/// such an array faults in by 2 MB pages, not 4 kB ones (on small pages, the page faults made a
/// set-up of millions of points grow faster than n log n). Below 4 MB it is plain `operator new` and `delete`; above, 2
/// MB aligned storage from `std::aligned_alloc`, on small pages where the system refuses huge ones.
#pragma once

#include <cstddef>
#include <new>
#include <vector>

namespace ffit {

namespace detail {
/// `bytes` of storage, 2 MB-aligned with huge pages asked for above 4 MB. \throw std::bad_alloc
void* allocate_large(std::size_t bytes);
/// Frees what `allocate_large(bytes)` returned.
void free_large(void* p, std::size_t bytes) noexcept;
} // namespace detail

/// The allocator (see the file's description); stateless, all instances equal.
template <class T>
struct LargeAllocator {
  using value_type = T; ///< the element type
  LargeAllocator() = default;
  /// From an allocator of another element type (stateless).
  template <class U>
  LargeAllocator(const LargeAllocator<U>&) noexcept {}
  /// Storage for `n` elements.
  T* allocate(std::size_t n) { return static_cast<T*>(detail::allocate_large(n * sizeof(T))); }
  /// Frees storage for `n` elements from `allocate(n)`.
  void deallocate(T* p, std::size_t n) noexcept { detail::free_large(p, n * sizeof(T)); }
  /// Every instance can free what another allocated.
  template <class U>
  bool operator==(const LargeAllocator<U>&) const noexcept {
    return true;
  }
  /// (see ==)
  template <class U>
  bool operator!=(const LargeAllocator<U>&) const noexcept {
    return false;
  }
};

/// A vector of millions of elements (see the file's description).
template <class T>
using LargeVector = std::vector<T, LargeAllocator<T>>;

} // namespace ffit
