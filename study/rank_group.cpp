#include "study/rank_group.h"

#include <algorithm>
#include <cstdlib>
#include <numeric>

#ifdef DIGIHYD_WITH_MPI
#include <mpi.h>
#endif

#include "core/config.h"

namespace digihyd {

namespace {

#ifdef DIGIHYD_WITH_MPI
// MPI_COMM_WORLD. Only the thread that created it calls MPI (MPI_THREAD_FUNNELED).
class MpiRanks final : public RankGroup {
 public:
  MpiRanks() {
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
  }
  ~MpiRanks() override { MPI_Finalize(); }
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void Barrier() override { MPI_Barrier(MPI_COMM_WORLD); }
  bool AnyOf(bool local) override {
    int in = local ? 1 : 0, out = 0;
    MPI_Allreduce(&in, &out, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    return out != 0;
  }

 private:
  int rank_ = 0, size_ = 1;
};
#endif

}  // namespace

bool StartedByMpirun() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"}) {
    if (std::getenv(v) != nullptr) return true;
  }
  return false;
}

bool BuiltWithMpi() {
#ifdef DIGIHYD_WITH_MPI
  return true;
#else
  return false;
#endif
}

std::unique_ptr<RankGroup> JoinLaunchRanks() {
  if (!StartedByMpirun()) return std::make_unique<SingleProcess>();
#ifdef DIGIHYD_WITH_MPI
  return std::make_unique<MpiRanks>();
#else
  throw InputError(
      "started by mpirun, but this digihyd is built without MPI (configure with "
      "-DDIGIHYD_WITH_MPI=ON), so every rank would run the whole study: run it without mpirun");
#endif
}

std::vector<std::size_t> PartitionJobs(const std::vector<double>& cost_hints, int rank, int size) {
  std::vector<std::size_t> order(cost_hints.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return cost_hints[a] > cost_hints[b]; });
  std::vector<std::size_t> mine;
  if (size < 1 || rank < 0 || rank >= size) return mine;
  for (std::size_t p = static_cast<std::size_t>(rank); p < order.size();
       p += static_cast<std::size_t>(size)) {
    mine.push_back(order[p]);
  }
  return mine;
}

}  // namespace digihyd
