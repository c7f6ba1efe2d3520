#pragma once
// One background thread that runs tasks in the order they were given: demrun's frame writer, so
// that compressing and writing a frame (tens of milliseconds for 20,000 grains) overlaps the
// steps that follow. HDF5 is called by one thread at a time: every task that touches the file
// goes through here, and the caller drains the queue before it touches the file itself.
//
// A task that throws stops the queue: later tasks are dropped and the exception is rethrown on
// the caller's thread by the next submit() or drain(), so a failed write (a full disk) ends the
// run with its own message.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

namespace gj::io {

class Background {
 public:
  // At most `max_pending` tasks wait; submit() blocks beyond that (bounded memory).
  explicit Background(std::size_t max_pending = 4);
  ~Background();  // drains (errors are dropped: call drain() to see them) and joins
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;

  void submit(std::function<void()> task);
  void drain();  // waits until every task has run; rethrows the first failure

 private:
  void loop();
  void rethrow_locked(std::unique_lock<std::mutex>& lock);

  std::mutex mutex_;
  std::condition_variable wake_, idle_;
  std::deque<std::function<void()>> queue_;
  std::size_t max_pending_;
  bool busy_ = false, stop_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace gj::io
