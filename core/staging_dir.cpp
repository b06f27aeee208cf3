#include "core/staging_dir.h"

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <system_error>

#include <fmt/format.h>

#include "core/config.h"

namespace digihyd {

namespace fs = std::filesystem;

namespace {
std::atomic<int> g_counter{0};
}  // namespace

StagingDir::StagingDir(const std::string& final_dir) {
  fs::path f = fs::absolute(fs::path(final_dir)).lexically_normal();
  if (!f.has_filename()) f = f.parent_path();
  final_ = f.string();
  std::error_code ec;
  if (fs::exists(f, ec) && !fs::is_directory(f, ec)) {
    throw InputError(fmt::format("output folder {} exists and is not a folder", final_dir));
  }
  if (!fs::is_directory(f.parent_path(), ec)) {
    throw InputError(
        fmt::format("cannot write output folder {}: its parent folder {} does not "
                    "exist",
                    final_dir, f.parent_path().string()));
  }
  tmp_ = (f.parent_path() /
          fmt::format(".{}.tmp-{}-{}", f.filename().string(), ::getpid(), g_counter.fetch_add(1)))
             .string();
  fs::remove_all(tmp_, ec);
  if (!fs::create_directory(tmp_, ec)) {
    throw InputError(fmt::format("cannot create output folder {}: {}", final_dir,
                                 ec ? ec.message() : std::string("already exists")));
  }
}

StagingDir::~StagingDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
}

void StagingDir::Commit() {
  std::error_code ec;
  fs::path aside;
  if (fs::exists(final_, ec)) {
    aside = fs::path(tmp_).string() + ".old";
    fs::remove_all(aside, ec);
    fs::rename(final_, aside, ec);
    if (ec) throw InputError(fmt::format("cannot replace {}: {}", final_, ec.message()));
  }
  fs::rename(tmp_, final_, ec);
  if (ec) {
    std::error_code ec2;
    if (!aside.empty()) fs::rename(aside, final_, ec2);
    throw InputError(fmt::format("cannot write output folder {}: {}", final_, ec.message()));
  }
  committed_ = true;
  if (!aside.empty()) fs::remove_all(aside, ec);
}

}  // namespace digihyd
