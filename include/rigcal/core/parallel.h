// work(t) for t = 0 .. n - 1: t = 0 on the calling thread, the others on threads of their own; after all have
// joined, the first exception (in thread order) is rethrown. The passes over the records, the banded solves, the
// initialisation's camera poses.
#pragma once

#include <algorithm>
#include <exception>
#include <functional>
#include <thread>
#include <vector>

namespace rigcal {

inline void RunOnThreads(int n, const std::function<void(int)>& work) {
  n = std::max(1, n);
  std::vector<std::exception_ptr> failure(n);
  auto guarded = [&](int t) {
    try {
      work(t);
    } catch (...) {
      failure[t] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < n; ++t) pool.emplace_back(guarded, t);
  guarded(0);
  for (auto& t : pool) t.join();
  for (const auto& f : failure)
    if (f) std::rethrow_exception(f);
}

}  // namespace rigcal
