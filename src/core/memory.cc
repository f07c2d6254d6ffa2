#include "rigcal/core/memory.h"

#include <sys/mman.h>

#include <cstdint>

namespace rigcal {

void AdviseHugePages(void* p, std::size_t bytes) {
#ifdef MADV_HUGEPAGE
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  if (!p || bytes < 4 * kHuge) return;
  const std::uintptr_t a = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t lo = (a + kHuge - 1) & ~(kHuge - 1), hi = (a + bytes) & ~(kHuge - 1);
  if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);  // advice: a refusal changes nothing
#else
  (void)p;
  (void)bytes;
#endif
}

void ReserveOnHugePages(std::vector<double>* v, std::size_t n) {
  if (v->capacity() >= n) return;
  *v = {};
  v->reserve(n);
  AdviseHugePages(v->data(), sizeof(double) * n);
}

}  // namespace rigcal
