#include "core/interrupt.h"

#include <semaphore.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <mutex>
#include <thread>

namespace murk {
namespace {

std::atomic<bool> gCancel{false};
volatile sig_atomic_t gSignal = 0;
volatile sig_atomic_t gCount = 0;
sem_t gWake;

// The temporary output to remove on a forced exit: two buffers and an
// atomic index, so the handler always reads a complete path.
char gPending[2][4096];
std::atomic<int> gPendingSlot{-1};
std::mutex gPendingMutex;

void removePending() {
  const int slot = gPendingSlot.load();
  if (slot >= 0) ::unlink(gPending[slot]);  // async-signal-safe
}

void onSignal(int sig) {
  if (gCount > 0 && sig == SIGINT) {  // second Ctrl-C: now
    removePending();
    static const char msg[] = "murk: second SIGINT: exiting now; the output was not written\n";
    [[maybe_unused]] const ssize_t n = ::write(STDERR_FILENO, msg, sizeof msg - 1);
    ::_exit(128 + SIGINT);
  }
  ++gCount;
  if (gSignal == 0) gSignal = sig;
  gCancel.store(true);
  sem_post(&gWake);  // async-signal-safe
}

void watchdog() {
  while (sem_wait(&gWake) != 0) {}
  // The render polls the flag per pixel; give it up to a second to unwind
  // and exit by itself, then end the process.
  std::this_thread::sleep_for(std::chrono::milliseconds(900));
  removePending();
  static const char msg[] = "murk: interrupted; stopping the work in progress; the output was not written\n";
  [[maybe_unused]] const ssize_t n = ::write(STDERR_FILENO, msg, sizeof msg - 1);
  ::_exit(128 + int(gSignal));
}

}  // namespace

const std::atomic<bool>* installInterruptHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    sem_init(&gWake, 0, 0);
    std::thread(watchdog).detach();
    struct sigaction sa;
    std::memset(&sa, 0, sizeof sa);
    sa.sa_handler = onSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
  });
  return &gCancel;
}

int interruptSignal() { return int(gSignal); }

bool interruptRequested() { return gCancel.load(std::memory_order_relaxed); }

PendingOutput::PendingOutput(const std::string& path) {
  std::lock_guard<std::mutex> lock(gPendingMutex);
  const int slot = gPendingSlot.load() == 0 ? 1 : 0;
  std::strncpy(gPending[slot], path.c_str(), sizeof gPending[slot] - 1);
  gPending[slot][sizeof gPending[slot] - 1] = '\0';
  gPendingSlot.store(slot);
}

PendingOutput::~PendingOutput() {
  std::lock_guard<std::mutex> lock(gPendingMutex);
  gPendingSlot.store(-1);
}

}  // namespace murk
