// `murk render --display HOST:PORT`: streams the image to the tev viewer
// while it renders, over tev's TCP protocol (the one pbrt-v4's
// --display-server speaks). See display.cpp for the message formats.
#pragma once

#include <memory>
#include <string>

#include "image/image.h"

namespace murk {

class TevDisplay {
 public:
  // address: "HOST:PORT". Connecting happens on the display's own thread;
  // a viewer that is absent, refuses or goes away only produces a warning
  // (through warn, called from that thread) and the render goes on.
  TevDisplay(const std::string& address, const std::string& title, int width, int height,
             void (*warn)(const std::string&));
  ~TevDisplay();  // finish() if not called

  // Called by render workers when [x0, x1) x [y0, y1) is done: copies the
  // pixels into the display's buffer and marks them to send; never blocks on
  // the network.
  void tile(const Image& img, int x0, int y0, int x1, int y1);

  // Sends what is left (bounded wait: a stuck viewer costs at most a few
  // seconds) and stops the thread. Returns the number of tile updates sent.
  long finish();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// Messages of tev's protocol (little-endian, each prefixed by its total
// length as int32), built separately so the tests of the format can use them.
std::string tevCloseImage(const std::string& title);
std::string tevCreateImage(const std::string& title, int width, int height, bool grabFocus);
std::string tevUpdateImage(const std::string& title, const std::string& channel, int x, int y, int w, int h,
                           const float* values);

}  // namespace murk
