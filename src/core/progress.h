// A progress bar on stderr, throttled; silent when disabled.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>

namespace murk {

class Progress {
 public:
  Progress(uint64_t total, bool enabled, std::string label)
      : total_(total), enabled_(enabled), label_(std::move(label)), start_(std::chrono::steady_clock::now()) {}
  ~Progress() { finish(); }
  void add(uint64_t n) {
    if (!enabled_) return;
    std::lock_guard<std::mutex> lock(mu_);
    done_ += n;
    const auto now = std::chrono::steady_clock::now();
    if (done_ < total_ && now - last_ < std::chrono::milliseconds(200)) return;
    last_ = now;
    draw(now);
  }
  void finish() {
    if (!enabled_ || finished_) return;
    std::lock_guard<std::mutex> lock(mu_);
    finished_ = true;
    done_ = total_;
    draw(std::chrono::steady_clock::now());
    std::fputc('\n', stderr);
  }

 private:
  void draw(std::chrono::steady_clock::time_point now) {
    const double frac = total_ ? double(done_) / double(total_) : 1.0;
    const double el = std::chrono::duration<double>(now - start_).count();
    const int width = 30, filled = int(frac * width);
    std::string bar(size_t(filled), '=');
    bar.resize(size_t(width), ' ');
    const double eta = frac > 0 ? el / frac - el : 0;
    std::fprintf(stderr, "\r%s [%s] %5.1f%%  %.1fs elapsed, %.1fs left ", label_.c_str(), bar.c_str(), 100 * frac, el,
                 eta);
    std::fflush(stderr);
  }
  uint64_t total_, done_ = 0;
  bool enabled_, finished_ = false;
  std::string label_;
  std::chrono::steady_clock::time_point start_, last_{};
  std::mutex mu_;
};

}  // namespace murk
