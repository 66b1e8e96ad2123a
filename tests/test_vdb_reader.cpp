// The isolated VDB reader (issue 14): murk reads an untrusted file first in
// a fresh murk-vdb-read process (fork + exec, not a bare fork, which can
// deadlock when TBB's workers run) and trusts its exit status.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "media/vdb_medium.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

std::string smallVdb(const std::string& dir) {
  std::vector<float> d(4 * 4 * 4, 0.5f);
  const std::string p = dir + "/small.vdb";
  writeDenseAsVdb(p, "density", d.data(), 4, 4, 4, 0.1, Vec3(0.0));
  return p;
}

std::string script(const std::string& dir, const std::string& body) {
  const std::string p = dir + "/reader.sh";
  std::ofstream(p) << "#!/bin/sh\n" << body << "\n";
  EXPECT_EQ(std::system(("chmod +x " + p).c_str()), 0);
  return p;
}

}  // namespace

// The reader's verdict is what murk reports: a reader that fails with a
// message fails the read with that message, naming the file (each test runs
// in a process of its own, so MURK_VDB_READER is read fresh).
TEST(VdbReader, ItsFailureFailsTheReadWithItsMessage) {
  const std::string dir = tempDir();
  const std::string vdb = smallVdb(dir);
  ::setenv("MURK_VDB_READER", script(dir, "echo 'reader says no'; exit 1").c_str(), 1);
  try {
    inspectVdbFile(vdb);
    FAIL() << "the reader's failure was ignored";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("reader says no"), std::string::npos) << m;
    EXPECT_NE(m.find(vdb), std::string::npos) << m;
  }
}

// A reader killed by a signal (as OpenVDB 10's heap overflow aborts it): the
// file is reported corrupt, naming the grid for a medium.
TEST(VdbReader, ACrashInTheReaderReportsTheFileCorrupt) {
  const std::string dir = tempDir();
  const std::string vdb = smallVdb(dir);
  ::setenv("MURK_VDB_READER", script(dir, "kill -ABRT $$").c_str(), 1);
  MediumDesc d;
  d.type = MediumDesc::Type::Vdb;
  d.file = vdb;
  d.jsonPath = "media[0]";
  d.sigmaS = RGB(1.0);
  try {
    loadVdbMedium(d, "s.json");
    FAIL() << "the reader's crash was ignored";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("corrupt"), std::string::npos) << m;
    EXPECT_NE(m.find("\"density\""), std::string::npos) << m;
    EXPECT_NE(m.find("media[0]"), std::string::npos) << m;
  }
}

// The real reader (found beside the test binary's build tree) reads a good
// file, and the result is the in-process read's.
TEST(VdbReader, TheBuiltReaderReadsAGoodFile) {
  const std::string dir = tempDir();
  const std::string vdb = smallVdb(dir);
  ::setenv("MURK_VDB_READER", (std::string(MURK_BUILD_TOOLS_DIR) + "/murk-vdb-read").c_str(), 1);
  const auto grids = inspectVdbFile(vdb);
  ASSERT_EQ(grids.size(), 1u);
  EXPECT_EQ(grids[0].name, "density");
  EXPECT_EQ(grids[0].activeVoxels, 64u);
}
