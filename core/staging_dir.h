#pragma once
// All-or-nothing output folders. Files are written into a hidden temporary sibling of the
// target ("<parent>/.<name>.tmp-<pid>-<n>"); Commit() swaps it into place (an existing folder
// of that name is moved aside first and removed only after the swap). A StagingDir destroyed
// without Commit() removes everything it wrote, so a failed run leaves no output behind.

#include <string>

namespace digihyd {

class StagingDir {
 public:
  // Throws InputError when the target exists and is not a folder, its parent folder does not
  // exist, or the temporary folder cannot be created.
  explicit StagingDir(const std::string& final_dir);
  ~StagingDir();
  StagingDir(const StagingDir&) = delete;
  StagingDir& operator=(const StagingDir&) = delete;

  const std::string& path() const { return tmp_; }
  const std::string& final_path() const { return final_; }
  std::string File(const std::string& name) const { return tmp_ + "/" + name; }
  // Moves the staged folder onto the target. Throws InputError on failure (the previous
  // folder, if any, is restored).
  void Commit();

 private:
  std::string final_;
  std::string tmp_;
  bool committed_ = false;
};

}  // namespace digihyd
