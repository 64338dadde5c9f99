// In-memory stream pair (null-modem cable in a process).
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>

#include "svnav/error.hpp"
#include "svnav/link.hpp"

namespace svnav {
namespace {

// One direction of the cable.
struct Channel {
  std::mutex mutex;
  std::condition_variable readable;
  std::deque<std::uint8_t> bytes;
  bool writer_gone = false;
  bool reader_gone = false;
};

class PipeEnd final : public ByteStream {
 public:
  PipeEnd(std::shared_ptr<Channel> in, std::shared_ptr<Channel> out, std::size_t capacity,
          std::string name)
      : in_(std::move(in)), out_(std::move(out)), capacity_(capacity), name_(std::move(name)) {}

  ~PipeEnd() override {
    {
      std::lock_guard<std::mutex> lock(out_->mutex);
      out_->writer_gone = true;
    }
    out_->readable.notify_all();
    std::lock_guard<std::mutex> lock(in_->mutex);
    in_->reader_gone = true;
  }

  IoResult read(std::uint8_t* buf, std::size_t max, int timeout_ms) override {
    std::unique_lock<std::mutex> lock(in_->mutex);
    if (in_->bytes.empty() && !in_->writer_gone && timeout_ms > 0) {
      // Only this optional wait uses a clock; RobotLink always reads with timeout 0.
      in_->readable.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                             [&] { return !in_->bytes.empty() || in_->writer_gone; });
    }
    IoResult r;
    while (r.bytes < max && !in_->bytes.empty()) {
      buf[r.bytes++] = in_->bytes.front();
      in_->bytes.pop_front();
    }
    r.closed = in_->bytes.empty() && in_->writer_gone && r.bytes == 0;
    return r;
  }

  IoResult write(const std::uint8_t* data, std::size_t n) override {
    IoResult r;
    {
      std::lock_guard<std::mutex> lock(out_->mutex);
      if (out_->reader_gone) {
        r.closed = true;
        return r;
      }
      const std::size_t room = capacity_ - std::min(capacity_, out_->bytes.size());
      r.bytes = std::min(room, n);
      out_->bytes.insert(out_->bytes.end(), data, data + r.bytes);
    }
    out_->readable.notify_all();
    return r;
  }

  std::string name() const override { return name_; }

 private:
  std::shared_ptr<Channel> in_, out_;
  std::size_t capacity_;
  std::string name_;
};

}  // namespace

StreamPair make_pipe_pair(std::size_t capacity_bytes, const std::string& name) {
  require(capacity_bytes > 0, "make_pipe_pair: capacity_bytes must be > 0, got 0");
  auto ab = std::make_shared<Channel>();
  auto ba = std::make_shared<Channel>();
  StreamPair p;
  p.a = std::make_unique<PipeEnd>(ba, ab, capacity_bytes, name + ":a");
  p.b = std::make_unique<PipeEnd>(ab, ba, capacity_bytes, name + ":b");
  return p;
}

}  // namespace svnav
