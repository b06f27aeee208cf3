#pragma once
// The processes that share one study: this process alone, or the ranks of an `mpirun -n K`
// launch (OpenMPI; only when built with -DDIGIHYD_WITH_MPI=ON). Ranks do not exchange results:
// each runs its share of the job list (PartitionJobs) and appends to its own part of the
// results folder (result_store.h), which every rank reads back after a barrier.

#include <memory>
#include <vector>

namespace digihyd {

class RankGroup {
 public:
  virtual ~RankGroup() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  virtual void Barrier() = 0;
  // True on every rank when `local` is true on any rank (a collective call).
  virtual bool AnyOf(bool local) = 0;
};

class SingleProcess final : public RankGroup {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  void Barrier() override {}
  bool AnyOf(bool local) override { return local; }
};

// True when this process was started by mpirun/mpiexec (OpenMPI, MPICH or a PMI launcher).
bool StartedByMpirun();
// True when this build can join the ranks of an mpirun launch.
bool BuiltWithMpi();

// The ranks of this launch: MPI when started by mpirun (initialized here, finalized when the
// returned group is destroyed), else SingleProcess. Throws InputError when started by mpirun in
// a build without MPI (each rank would otherwise run the whole study).
std::unique_ptr<RankGroup> JoinLaunchRanks();

// The jobs rank `rank` of `size` runs, in the order it runs them: the job list ordered by
// decreasing cost (stable: equal costs keep list order), dealt round-robin over the ranks, so
// every job goes to exactly one rank and the long jobs are spread evenly.
std::vector<std::size_t> PartitionJobs(const std::vector<double>& cost_hints, int rank, int size);

}  // namespace digihyd
