// A stand-in for the C library's fsync and fdatasync that always fail with EIO, preloaded into the tool
// (LD_PRELOAD) by cli_test: a write that cannot be made durable must be an error, and leave the old
// file whole.
#include <cerrno>

extern "C" int fsync(int) {
  errno = EIO;
  return -1;
}
extern "C" int fdatasync(int) {
  errno = EIO;
  return -1;
}
