#include "ffit/kernel/large_buffer.h"

#include <cstdlib>

#include <sys/mman.h>

namespace ffit::detail {
namespace {

constexpr std::size_t huge_page = std::size_t{2} << 20; // (x86-64's transparent huge page)
constexpr std::size_t large = std::size_t{4} << 20;

} // namespace

void* allocate_large(std::size_t bytes) {
  if (bytes < large) return ::operator new(bytes);
  const std::size_t rounded = (bytes + huge_page - 1) / huge_page * huge_page;
  void* p = std::aligned_alloc(huge_page, rounded);
  if (!p) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
  madvise(p, rounded, MADV_HUGEPAGE); // (a request: refused, the pages are small ones)
#endif
  return p;
}

void free_large(void* p, std::size_t bytes) noexcept {
  if (!p) return;
  if (bytes < large)
    ::operator delete(p);
  else
    std::free(p);
}

} // namespace ffit::detail
