#pragma once
// Counts heap allocations while armed, to prove that per-step functions allocate nothing.
// Include from exactly one test file per executable: it replaces the global operator new and
// delete (all plain, array and nothrow forms, on malloc/free, so sanitizers see matched pairs).

#include <atomic>
#include <cstdlib>
#include <new>

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

namespace digihyd::testing_alloc {
inline std::atomic<bool> armed{false};
inline std::atomic<long> count{0};
inline void* Allocate(std::size_t n) noexcept {
  if (armed.load()) ++count;
  return std::malloc(n == 0 ? 1 : n);
}
// RAII window: counts allocations between construction and Stop().
class Window {
 public:
  Window() {
    count = 0;
    armed = true;
  }
  ~Window() { armed = false; }
  long Stop() {
    armed = false;
    return count.load();
  }
};
}  // namespace digihyd::testing_alloc

void* operator new(std::size_t n) {
  if (void* p = digihyd::testing_alloc::Allocate(n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  if (void* p = digihyd::testing_alloc::Allocate(n)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  return digihyd::testing_alloc::Allocate(n);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return digihyd::testing_alloc::Allocate(n);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
