// BackgroundPool: the coordinator's threads for long work -- a song's global stage
// (JobBackend::Plan) and a finished job's stitching and output files (WriteFinishedJob: FK, BVH,
// video) -- so the server thread keeps answering heartbeats and clients meanwhile (a video
// render on the server thread would get every worker evicted for silence).
//
// A task runs on a pool thread and returns a completion; completions run on the server thread,
// in RunCompletions(), where they may touch the scheduler. Each pool thread owns one inproc PUSH
// socket connected to `notify_endpoint` and sends a one-byte wake-up there after it queued a
// completion; the server thread (which owns the PULL end) then calls RunCompletions().
//
// A task that throws is logged and yields no completion: tasks catch their own exceptions
// (turning them into a job's failure); the pool's catch only keeps the thread alive.
//
// Thread safety: Post() may be called from any thread, RunCompletions() from one thread.
#ifndef LODGE_COORDINATOR_BACKGROUND_POOL_H_
#define LODGE_COORDINATOR_BACKGROUND_POOL_H_

#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "common/base/work_queue.h"

namespace lodge::coordinator {

class BackgroundPool {
 public:
  using Completion = std::function<void()>;
  using Task = std::function<Completion()>;

  BackgroundPool(zmq::context_t& context, int threads, std::string notify_endpoint);
  // Finishes the task in progress on each thread; drops queued tasks and unrun completions (the
  // job store still has those jobs unfinished, so a restart redoes them).
  ~BackgroundPool();
  BackgroundPool(const BackgroundPool&) = delete;
  BackgroundPool& operator=(const BackgroundPool&) = delete;

  void Post(Task task);
  // Runs the completions of the tasks finished so far, in the order they finished.
  void RunCompletions();

 private:
  void Run();

  zmq::context_t& context_;
  const std::string notify_endpoint_;
  WorkQueue<Task> queue_;
  std::mutex mu_;
  std::vector<Completion> done_;  // guarded by mu_
  std::vector<std::thread> threads_;
};

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_BACKGROUND_POOL_H_
