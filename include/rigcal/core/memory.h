// Large buffers on the kernel's transparent huge pages where it offers them (Debian's default mode is madvise: only
// for memory that asks). A fresh 154 MB matrix (EuRoC imu_april's W = L^-1 H_nc) otherwise takes 37,600 page faults
// at its first touch, each a trap into the kernel; on 2 MB pages it takes 77.
#pragma once

#include <cstddef>
#include <vector>

namespace rigcal {

// Asks for huge pages on the 2 MB-aligned part of [p, p + bytes), before its first touch. Nothing for a buffer under
// 8 MB (the heap's own memory is left alone) or where the kernel refuses; the contents are unchanged either way.
void AdviseHugePages(void* p, std::size_t bytes);

// Gives *v room for n values on fresh storage advised as above, when it has less (its values are then dropped);
// otherwise leaves it as it is. The caller then sizes it (resize, assign), which touches the pages.
void ReserveOnHugePages(std::vector<double>* v, std::size_t n);

}  // namespace rigcal
