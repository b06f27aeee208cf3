#pragma once
// Counts heap allocations while armed, to show that per-step functions (a controller's Step())
// allocate nothing: used by the tests and by `digihyd bench`. Include from exactly one source
// file per executable: it replaces the global operator new and delete (plain, array, nothrow
// and aligned forms, on malloc / aligned_alloc / free, so sanitizers see matched pairs). When
// not armed the cost is one relaxed atomic load per allocation.

#include <atomic>
#include <cstdlib>
#include <new>

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

namespace digihyd::allocation_count {
inline std::atomic<bool> armed{false};
inline std::atomic<long> count{0};
inline void* Allocate(std::size_t n) noexcept {
  if (armed.load(std::memory_order_relaxed)) count.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n == 0 ? 1 : n);
}
inline void* AllocateAligned(std::size_t n, std::align_val_t a) noexcept {
  if (armed.load(std::memory_order_relaxed)) count.fetch_add(1, std::memory_order_relaxed);
  const auto al = static_cast<std::size_t>(a);
  return std::aligned_alloc(al, ((n == 0 ? 1 : n) + al - 1) / al * al);
}
// RAII window: counts allocations between construction and Stop() (or destruction).
class Window {
 public:
  Window() {
    count = 0;
    armed = true;
  }
  ~Window() { armed = false; }
  Window(const Window&) = delete;
  Window& operator=(const Window&) = delete;
  long Stop() {
    armed = false;
    return count.load();
  }
};
}  // namespace digihyd::allocation_count

void* operator new(std::size_t n) {
  if (void* p = digihyd::allocation_count::Allocate(n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  if (void* p = digihyd::allocation_count::Allocate(n)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  return digihyd::allocation_count::Allocate(n);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return digihyd::allocation_count::Allocate(n);
}
void* operator new(std::size_t n, std::align_val_t a) {
  if (void* p = digihyd::allocation_count::AllocateAligned(n, a)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) {
  if (void* p = digihyd::allocation_count::AllocateAligned(n, a)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return digihyd::allocation_count::AllocateAligned(n, a);
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return digihyd::allocation_count::AllocateAligned(n, a);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
