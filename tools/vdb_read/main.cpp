// murk-vdb-read: reads a VDB file, or one grid of it, in a process of its own
// and reports through its exit status. murk starts it before reading an
// untrusted file itself (media/vdb_medium.cpp, readInChildFirst), so that a
// corrupt file crashing OpenVDB 10's reader takes down this process instead
// of the render. A fresh process, not a bare fork: a fork of a process with
// running TBB workers can deadlock in OpenVDB's parallel code.
//   murk-vdb-read inspect FILE          (what `murk info` reads)
//   murk-vdb-read grid FILE GRID WHERE  (what a medium reads)
// Exit 0: read cleanly; 2: murk refused it with a message of its own (the
// caller's read repeats it); 1: OpenVDB failed, its message on stdout.
#include "media/vdb_medium.h"

int main(int argc, char** argv) { return murk::vdbReadChildMain(argc, argv); }
