// SIGINT / SIGTERM for renders on a farm: the first signal asks the render
// to stop (RenderOptions::cancel; it stops at the next pixel and throws
// murk::Interrupted), and a watchdog ends the process if it has not stopped
// within a second (photon tracing polls interruptRequested() per photon,
// free-flight sampling every 2^16 steps); a second SIGINT exits at
// once. Either way the output being written is removed first: outputs are
// written to a temporary name and renamed (image_io), so the previous file
// is never touched. Exit status 128 + signal (130, 143).
#pragma once

#include <atomic>
#include <string>

namespace murk {

// Installs the handlers (once) and returns the flag to pass as
// RenderOptions::cancel.
const std::atomic<bool>* installInterruptHandlers();

// True once SIGINT or SIGTERM arrived (for loops that have no
// RenderOptions, such as photon tracing and free-flight sampling).
bool interruptRequested();

// The signal received (SIGINT, SIGTERM), or 0.
int interruptSignal();

// While alive, a forced exit removes `path` (a temporary output) first.
class PendingOutput {
 public:
  explicit PendingOutput(const std::string& path);
  ~PendingOutput();
  PendingOutput(const PendingOutput&) = delete;
  PendingOutput& operator=(const PendingOutput&) = delete;
};

}  // namespace murk
