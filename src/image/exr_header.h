// The sizes an OpenEXR header declares, read by murk before OpenImageIO
// opens the file: OpenEXR 3.1 allocates line buffers, compressors and chunk
// offset tables from these numbers as the file is opened (before murk sees
// the ImageSpec), so a corrupt header declaring a 2.4-million-pixel-wide
// image cost 600 MB and seconds per file (issue 14, the EXR fuzz target).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace murk {

struct ExrPartSize {
  int64_t width = 64, height = 64;  // OpenEXR's default data window (0,0)-(63,63)
  int64_t channels = 0;
  int64_t linesPerChunk = 1;  // scan lines per compressed chunk (by compression)
  bool tiled = false;
  int64_t tileWidth = 0, tileHeight = 0;
  int levelMode = 0;        // tiles: 0 one level, 1 mip maps, 2 rip maps
  int64_t chunkCount = -1;  // multi-part files: the chunkCount attribute
};

// The headers of an EXR file (one per part), or an empty list when the
// bytes do not start with the EXR magic number (left to OpenImageIO).
// Throws Error naming `path` on a header that cannot be parsed.
std::vector<ExrPartSize> readExrHeaderSizes(const std::string& path);

// Refuses (Error naming `path` and the number) a part whose buffers, as
// OpenEXR sizes them, would pass maxValues values: width x height x
// channels; width x max(height, lines per chunk) x channels (a chunk's
// buffers); tile width x height x channels; and the number of tiles (each
// an 8-byte offset; in a multi-part file, its chunkCount). Width and height
// are at most maxSide.
void checkExrHeaderSizes(const std::string& path, const std::vector<ExrPartSize>& parts, uint64_t maxValues,
                         int64_t maxSide);

}  // namespace murk
