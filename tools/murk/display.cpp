// tev's IPC protocol, as pbrt-v4 (src/pbrt/util/display.cpp) and tev
// (src/Ipc.cpp) define it. Every message is
//   int32 total_length (including these 4 bytes) | uint8 type | payload
// with little-endian integers and floats and NUL-terminated strings:
//   CloseImage  (2): string image_name
//   UpdateImage (3): uint8 grab_focus, string image_name, string channel,
//                    int32 x, y, width, height, float32 values[width * height]
//                    (row-major; one channel per message)
//   CreateImage (4): uint8 grab_focus, string image_name, int32 width,
//                    height, n_channels, string channel_names[n_channels]
// murk sends CloseImage then CreateImage for the output's name (so a render
// run again replaces the viewer's old image), then UpdateImage for R, G and
// B of every tile as the render finishes it; the image stays open in the
// viewer at the end.
#include "display.h"

#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

#include "core/error.h"

namespace murk {

namespace {

void put(std::string& m, const void* p, size_t n) { m.append(static_cast<const char*>(p), n); }
void putI32(std::string& m, int32_t v) {
  const uint8_t b[4] = {uint8_t(v), uint8_t(v >> 8), uint8_t(v >> 16), uint8_t(uint32_t(v) >> 24)};
  put(m, b, 4);
}
void putStr(std::string& m, const std::string& s) { m.append(s.c_str(), s.size() + 1); }
std::string begin(uint8_t type) {
  std::string m(4, '\0');
  m.push_back(char(type));
  return m;
}
std::string end(std::string m) {
  const int32_t n = int32_t(m.size());
  std::string len;
  putI32(len, n);
  m.replace(0, 4, len);
  return m;
}

constexpr int kDisplayTile = 64;  // tiles sent to the viewer (render tiles are coalesced into these)

}  // namespace

std::string tevCloseImage(const std::string& title) {
  std::string m = begin(2);
  putStr(m, title);
  return end(std::move(m));
}

std::string tevCreateImage(const std::string& title, int width, int height, bool grabFocus) {
  std::string m = begin(4);
  m.push_back(char(grabFocus ? 1 : 0));
  putStr(m, title);
  putI32(m, width);
  putI32(m, height);
  putI32(m, 3);
  for (const char* c : {"R", "G", "B"}) putStr(m, c);
  return end(std::move(m));
}

std::string tevUpdateImage(const std::string& title, const std::string& channel, int x, int y, int w, int h,
                           const float* values) {
  std::string m = begin(3);
  m.push_back(0);  // grab focus
  putStr(m, title);
  putStr(m, channel);
  for (int v : {x, y, w, h}) putI32(m, v);
  static_assert(sizeof(float) == 4, "float32");
  for (int i = 0; i < w * h; ++i) {
    uint32_t u;
    std::memcpy(&u, &values[i], 4);
    putI32(m, int32_t(u));
  }
  return end(std::move(m));
}

struct TevDisplay::Impl {
  std::string host, port, title;
  int W, H, tilesX, tilesY;
  void (*warn)(const std::string&);
  std::mutex mu;
  std::condition_variable cv;
  std::vector<float> rgb;      // the display's copy of the image
  std::vector<uint8_t> dirty;  // per display tile
  bool anyDirty = false, stop = false;
  std::thread thread;
  int fd = -1;
  bool created = false, warned = false;
  long sent = 0;
  std::chrono::steady_clock::time_point nextConnect{};

  void connectNow() {
    addrinfo hints{}, *res = nullptr;
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    if (const int e = getaddrinfo(host.c_str(), port.c_str(), &hints, &res); e != 0) {
      warnOnce(strCat("display ", host, ":", port, ": ", gai_strerror(e)));
      return;
    }
    for (addrinfo* a = res; a; a = a->ai_next) {
      const int s = socket(a->ai_family, a->ai_socktype, a->ai_protocol);
      if (s < 0) continue;
      timeval tv{1, 0};  // a stuck viewer blocks this thread at most 1 s per send
      setsockopt(s, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
      if (::connect(s, a->ai_addr, a->ai_addrlen) == 0) {
        fd = s;
        break;
      }
      ::close(s);
    }
    freeaddrinfo(res);
    if (fd < 0)
      warnOnce(strCat("display ", host, ":", port, ": cannot connect (", std::strerror(errno),
                      "); rendering without it, retrying"));
    created = false;
  }

  void warnOnce(const std::string& msg) {
    if (!warned && warn) warn(msg);
    warned = true;
  }

  bool sendAll(const std::string& m) {
    if (fd < 0) return false;
    size_t off = 0;
    while (off < m.size()) {
      const ssize_t n = ::send(fd, m.data() + off, m.size() - off, MSG_NOSIGNAL);
      if (n <= 0) {
        warnOnce(strCat("display ", host, ":", port, ": the viewer went away (", std::strerror(errno),
                        "); rendering goes on"));
        ::close(fd);
        fd = -1;
        nextConnect = std::chrono::steady_clock::now() + std::chrono::seconds(1);
        return false;
      }
      off += size_t(n);
    }
    return true;
  }

  // Sends the dirty tiles (all tiles after a reconnect). Runs on the display thread.
  void flush() {
    if (fd < 0) {
      if (std::chrono::steady_clock::now() < nextConnect) return;
      connectNow();
      if (fd < 0) {
        nextConnect = std::chrono::steady_clock::now() + std::chrono::seconds(1);
        return;
      }
    }
    if (!created) {
      if (!sendAll(tevCloseImage(title)) || !sendAll(tevCreateImage(title, W, H, true))) return;
      created = true;
      if (sent > 0) {
        // A reconnect: the viewer's image is new, so every tile goes again.
        std::lock_guard<std::mutex> lk(mu);
        std::fill(dirty.begin(), dirty.end(), 1);
      }
    }
    std::vector<int> tiles;
    std::vector<float> buf;
    {
      std::lock_guard<std::mutex> lk(mu);
      for (int t = 0; t < tilesX * tilesY; ++t)
        if (dirty[t]) {
          tiles.push_back(t);
          dirty[t] = 0;
        }
      anyDirty = false;
      // Copy the tiles out so the workers never wait on the network.
      for (int t : tiles) {
        const int x0 = (t % tilesX) * kDisplayTile, y0 = (t / tilesX) * kDisplayTile;
        const int x1 = std::min(W, x0 + kDisplayTile), y1 = std::min(H, y0 + kDisplayTile);
        for (int y = y0; y < y1; ++y)
          buf.insert(buf.end(), rgb.begin() + (size_t(y) * W + x0) * 3, rgb.begin() + (size_t(y) * W + x1) * 3);
      }
    }
    size_t off = 0;
    std::vector<float> ch;
    for (size_t i = 0; i < tiles.size(); ++i) {
      const int t = tiles[i];
      const int x0 = (t % tilesX) * kDisplayTile, y0 = (t / tilesX) * kDisplayTile;
      const int w = std::min(W, x0 + kDisplayTile) - x0, h = std::min(H, y0 + kDisplayTile) - y0;
      bool ok = true;
      for (int c = 0; c < 3 && ok; ++c) {
        ch.resize(size_t(w) * h);
        for (int k = 0; k < w * h; ++k) ch[k] = buf[off + size_t(k) * 3 + c];
        ok = sendAll(tevUpdateImage(title, std::string(1, "RGB"[c]), x0, y0, w, h, ch.data()));
      }
      off += size_t(w) * h * 3;
      if (!ok) {
        // Lost the viewer: on reconnect the whole image goes again.
        std::lock_guard<std::mutex> lk(mu);
        std::fill(dirty.begin(), dirty.end(), 1);
        anyDirty = true;
        return;
      }
      ++sent;
    }
  }

  void run() {
    std::unique_lock<std::mutex> lk(mu);
    while (!stop) {
      cv.wait_for(lk, std::chrono::milliseconds(100), [&] { return stop || anyDirty; });
      if (stop) break;
      lk.unlock();
      flush();
      lk.lock();
      // No viewer: sleep until the next connection attempt (the tiles stay
      // marked), rather than spinning on them and taking a core from the render.
      if (fd < 0) cv.wait_until(lk, nextConnect, [&] { return stop; });
    }
  }
};

TevDisplay::TevDisplay(const std::string& address, const std::string& title, int width, int height,
                       void (*warn)(const std::string&))
    : impl_(new Impl) {
  Impl& d = *impl_;
  const size_t colon = address.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == address.size())
    fail("--display expects HOST:PORT (e.g. 127.0.0.1:14158), got \"", address, "\"");
  d.host = address.substr(0, colon);
  d.port = address.substr(colon + 1);
  if (d.host.size() > 2 && d.host.front() == '[' && d.host.back() == ']') d.host = d.host.substr(1, d.host.size() - 2);
  d.title = title;
  d.W = width;
  d.H = height;
  d.warn = warn;
  d.tilesX = (width + kDisplayTile - 1) / kDisplayTile;
  d.tilesY = (height + kDisplayTile - 1) / kDisplayTile;
  d.rgb.assign(size_t(width) * height * 3, 0.0f);
  d.dirty.assign(size_t(d.tilesX) * d.tilesY, 0);
  d.thread = std::thread([this] { impl_->run(); });
}

void TevDisplay::tile(const Image& img, int x0, int y0, int x1, int y1) {
  Impl& d = *impl_;
  if (x1 <= x0 || y1 <= y0 || img.width != d.W || img.height != d.H) return;
  {
    std::lock_guard<std::mutex> lk(d.mu);
    for (int y = y0; y < y1; ++y)
      std::memcpy(&d.rgb[(size_t(y) * d.W + x0) * 3], img.pixel(x0, y), sizeof(float) * 3 * size_t(x1 - x0));
    for (int ty = y0 / kDisplayTile; ty <= (y1 - 1) / kDisplayTile; ++ty)
      for (int tx = x0 / kDisplayTile; tx <= (x1 - 1) / kDisplayTile; ++tx) d.dirty[size_t(ty) * d.tilesX + tx] = 1;
    d.anyDirty = true;
  }
  d.cv.notify_one();
}

long TevDisplay::finish() {
  Impl& d = *impl_;
  if (d.thread.joinable()) {
    {
      std::lock_guard<std::mutex> lk(d.mu);
      d.stop = true;
    }
    d.cv.notify_one();
    d.thread.join();
    // One last flush for the tiles finished after the thread's last pass
    // (one connection attempt at most, sends bounded by SO_SNDTIMEO).
    d.nextConnect = {};
    d.flush();
    if (d.fd >= 0) ::close(d.fd);
    d.fd = -1;
  }
  return d.sent;
}

TevDisplay::~TevDisplay() { finish(); }

}  // namespace murk
