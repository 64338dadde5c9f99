// A small persistent thread pool for row-band parallelism (private to the matcher module).
//
// std::thread per frame would cost tens of microseconds per band; OpenCV's parallel_for_ follows
// the process-wide cv::setNumThreads. The pool belongs to one BlockMatcher, so its thread count
// is that matcher's `threads` parameter and nothing global changes.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace svnav::detail {

/// Non-owning reference to a callable `void(int)`; copying it never allocates.
class TaskRef {
 public:
  template <class F>
  TaskRef(F& f)  // NOLINT(google-explicit-constructor): a view, like std::function_ref
      : object_(&f), call_([](void* o, int i) { (*static_cast<F*>(o))(i); }) {}
  void operator()(int i) const { call_(object_, i); }

 private:
  void* object_;
  void (*call_)(void*, int);
};

class WorkerPool {
 public:
  /// `threads` >= 1 threads in total: threads - 1 workers plus the caller of run().
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  /// Runs task(i) for every i in [0, count) on the workers and the calling thread and returns
  /// when all have finished. Tasks must not throw.
  void run(int count, TaskRef task);

 private:
  void worker_loop();
  void work();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_;
  std::condition_variable done_;
  uint64_t generation_ = 0;  // guarded by mutex_
  int busy_workers_ = 0;     // guarded by mutex_
  bool stop_ = false;        // guarded by mutex_
  const TaskRef* task_ = nullptr;
  int count_ = 0;
  std::atomic<int> next_{0};
};

}  // namespace svnav::detail
