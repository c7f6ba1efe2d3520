#include "io/background.hpp"

#include <csignal>

#include <pthread.h>

namespace gj::io {

Background::Background(std::size_t max_pending) : max_pending_(max_pending) {
  // The thread blocks SIGINT and SIGTERM (it inherits this mask), so they reach the stepping
  // thread, which checks for them between steps.
  sigset_t block, old;
  sigemptyset(&block);
  sigaddset(&block, SIGINT);
  sigaddset(&block, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &block, &old);
  thread_ = std::thread([this] { loop(); });
  pthread_sigmask(SIG_SETMASK, &old, nullptr);
}

Background::~Background() {
  {
    std::unique_lock lock(mutex_);
    idle_.wait(lock, [&] { return queue_.empty() && !busy_; });
    stop_ = true;
  }
  wake_.notify_one();
  thread_.join();
}

void Background::rethrow_locked(std::unique_lock<std::mutex>& lock) {
  if (!error_) return;
  const std::exception_ptr e = error_;
  error_ = nullptr;
  lock.unlock();
  std::rethrow_exception(e);
}

void Background::submit(std::function<void()> task) {
  std::unique_lock lock(mutex_);
  idle_.wait(lock, [&] { return queue_.size() < max_pending_ || error_; });
  rethrow_locked(lock);
  queue_.push_back(std::move(task));
  lock.unlock();
  wake_.notify_one();
}

void Background::drain() {
  std::unique_lock lock(mutex_);
  // (a failure empties the queue, so this also returns once a task has failed)
  idle_.wait(lock, [&] { return queue_.empty() && !busy_; });
  rethrow_locked(lock);
}

void Background::loop() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return stop_ || !queue_.empty(); });
    if (queue_.empty()) return;  // stop_
    std::function<void()> task = std::move(queue_.front());
    queue_.pop_front();
    busy_ = true;
    lock.unlock();
    std::exception_ptr failed;
    try {
      task();
    } catch (...) {
      failed = std::current_exception();
    }
    lock.lock();
    busy_ = false;
    if (failed) {
      if (!error_) error_ = failed;
      queue_.clear();  // what follows a failed write is not written
    }
    idle_.notify_all();
  }
}

}  // namespace gj::io
