#include "sim/pil.hpp"

#include "host/dcu_config.hpp"

#include "firmware/key_record.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <linux/sockios.h>
#include <sys/ioctl.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>

#include <sodium.h>

namespace sim {

namespace w = dcu::wire;
namespace plant = fw::plant;
using tripod::Error;

namespace {

Error fail(const std::string& m) { return Error{Error::Code::internal, "pil: " + m}; }

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// connects to the socket QEMU serves at path, for up to `timeout` seconds while process `pid` lives
// (an emulator that cannot start, or exits at once, is not waited for: it is reaped, and pid set to -1)
int connect_unix(const std::string& path, double timeout, pid_t& pid) {
  const double end = now() + timeout;
  while (now() < end) {
    if (pid <= 0) return -1;
    if (waitpid(pid, nullptr, WNOHANG) == pid) return pid = -1, -1;
    const int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
    if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) return fd;
    close(fd);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return -1;
}

bool write_all(int fd, const uint8_t* p, size_t n) {
  while (n > 0) {
    const ssize_t k = ::write(fd, p, n);
    if (k < 0 && errno == EINTR) continue;
    if (k < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      std::this_thread::sleep_for(std::chrono::microseconds(50));
      continue;
    }
    if (k <= 0) return false;
    p += k, n -= size_t(k);
  }
  return true;
}

}  // namespace

tripod::Outcome<ImageSize> image_size(const std::string& elf) {
  std::ifstream in(elf, std::ios::binary);
  std::vector<uint8_t> b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (b.size() < 52 || std::memcmp(b.data(), "\x7f" "ELF", 4) != 0 || b[4] != 1) return fail(elf + ": not a 32-bit ELF file");
  const uint32_t shoff = w::get32(&b[32]);
  const uint16_t shentsize = w::get16(&b[46]), shnum = w::get16(&b[48]);
  if (shentsize < 40 || uint64_t(shoff) + uint64_t(shnum) * shentsize > b.size()) return fail(elf + ": a bad section table");
  ImageSize s;
  for (uint16_t k = 0; k < shnum; ++k) {
    const uint8_t* h = &b[shoff + size_t(k) * shentsize];
    const uint32_t type = w::get32(h + 4), flags = w::get32(h + 8), addr = w::get32(h + 12), size = w::get32(h + 20);
    if (!(flags & 2)) continue;  // SHF_ALLOC
    const bool in_flash = addr >= 0x08000000 && addr < 0x08100000;
    const bool nobits = type == 8;  // SHT_NOBITS: .bss
    if (in_flash) s.flash += size;
    else if (addr >= 0x20000000 && addr < 0x20030000) {
      s.ram += size;
      if (!nobits) s.flash += size;  // .data's initial values live in flash
    }
  }
  return s;
}

namespace {
RigOptions with_epos(RigOptions o) {
  o.epos = true;  // the firmware always talks to its EPOS on USART3
  return o;
}
}  // namespace

Pil::Pil(const tripod::Robot& r, const PilOptions& o, const dcu::Config<float>& c)
    : r_(&r), o_(o), cfg_(c), rig_(r, with_epos(o.rig), o.start) {}

Pil::~Pil() {
  for (int fd : {plant_, host_, epos_, monitor_})
    if (fd >= 0) close(fd);
  if (pid_ > 0) {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
  if (!dir_.empty()) {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
}

tripod::Outcome<std::unique_ptr<Pil>> Pil::start(const tripod::Robot& r, const PilOptions& o, const uint8_t key[32]) {
  if (!std::filesystem::exists(o.firmware)) return fail("no firmware image " + o.firmware + " (build the project)");
  if (o.icount_shift < 0 || o.icount_shift > 10) return fail("icount shift in 0..10");
  auto made = host::dcu_record(r);
  if (!made) return made.error();
  const host::DcuRecord rec_of_robot = *made;
  auto cfg = host::dcu_config<float>(r);
  if (!cfg) return cfg.error();
  std::unique_ptr<Pil> p(new Pil(r, o, *cfg));
  if (auto ok = p->make_folder(key, rec_of_robot.bytes, sizeof rec_of_robot.bytes); !ok) return ok.error();
  if (auto ok = p->launch(p->qemu_args()); !ok) return ok.error();
  if (auto ok = p->connect_sockets(); !ok) return ok.error();
  if (auto ok = p->handshake(); !ok) return ok.error();
  // the firmware runs with its key: the key's record, the sockets' names (all four connected) and the
  // log's name are needed no more. Gone now, nothing is left behind however this process ends (QEMU,
  // killed with it, keeps the log's open file to itself)
  std::error_code ec;
  std::filesystem::remove_all(p->dir_, ec);
  if (ec) return fail("cannot remove " + p->dir_ + ": " + ec.message());
  p->dir_.clear();
  return p;
}

tripod::Outcome<void> Pil::make_folder(const uint8_t key[32], const uint8_t* robot_record, size_t robot_record_size) {
  char tmpl[] = "/tmp/tripod_pil_XXXXXX";
  if (!mkdtemp(tmpl)) return fail("cannot make a temporary folder");
  dir_ = tmpl;
  // the key sector, as scripts/flash.sh writes it: magic, key, CRC-32
  uint8_t rec[fw::kKeyRecordSize];
  fw::make_key_record(key, rec);
  {
    std::ofstream k(dir_ + "/key.bin", std::ios::binary);
    k.write(reinterpret_cast<const char*>(rec), sizeof rec);
  }
  sodium_memzero(rec, sizeof rec);
  // the configuration's sector, as a host's CONFIG leaves it: the robot file's record, the one given, or none
  {
    std::ofstream c(dir_ + "/config.bin", std::ios::binary);
    if (!o_.record.empty()) c.write(reinterpret_cast<const char*>(o_.record.data()), std::streamsize(o_.record.size()));
    else if (!o_.unconfigured) c.write(reinterpret_cast<const char*>(robot_record), std::streamsize(robot_record_size));
    else c.write("\xff\xff\xff\xff", 4);  // (erased flash)
  }
  return {};
}

std::vector<std::string> Pil::qemu_args() const {
  const std::string key_file = dir_ + "/key.bin", config_file = dir_ + "/config.bin";
  const std::string sock[3] = {dir_ + "/plant.sock", dir_ + "/host.sock", dir_ + "/epos.sock"};
  const std::string monitor = dir_ + "/monitor.sock";
  const char* names[3] = {"plant", "host", "epos"};
  std::vector<std::string> args = {o_.qemu, "-M", "netduinoplus2", "-nographic", "-monitor", "unix:" + monitor + ",server=on,wait=off", "-icount",
                                   "shift=" + std::to_string(o_.icount_shift) + ",sleep=off", "-kernel", o_.firmware, "-device",
                                   "loader,file=" + key_file + ",addr=0x080E0000,force-raw=on", "-device",
                                   "loader,file=" + config_file + ",addr=0x080C0000,force-raw=on"};
  // (a debugging aid: QEMU's log of exceptions and guest errors, where TRIPOD_PIL_QEMU_LOG says)
  if (const char* qlog = std::getenv("TRIPOD_PIL_QEMU_LOG")) {
    for (const char* x : {"-d", "int,guest_errors,unimp", "-D"}) args.push_back(x);
    args.push_back(qlog);
  }
  for (int i = 0; i < 3; ++i) {
    args.push_back("-chardev");
    args.push_back(std::string("socket,id=") + names[i] + ",path=" + sock[i] + ",server=on,wait=off");
    args.push_back("-serial");
    args.push_back(std::string("chardev:") + names[i]);
  }
  return args;
}

tripod::Outcome<void> Pil::launch(std::vector<std::string> args) {
  const std::string log = dir_ + "/qemu.log";
  const pid_t parent = getpid();
  pid_ = fork();
  if (pid_ == 0) {
    // QEMU goes with this process, however it ends (killed, it runs no destructor): left alone, QEMU
    // would keep spinning its -icount clock on a core, and its sockets' folder would stay
    if (prctl(PR_SET_PDEATHSIG, SIGKILL) != 0 || getppid() != parent) _exit(127);
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600), in = open("/dev/null", O_RDONLY);
    dup2(fd, 1), dup2(fd, 2), dup2(in, 0);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execvp(argv[0], argv.data());
    _exit(127);
  }
  if (pid_ < 0) return fail("cannot start " + o_.qemu);
  return {};
}

tripod::Outcome<void> Pil::connect_sockets() {
  const std::string sock[3] = {dir_ + "/plant.sock", dir_ + "/host.sock", dir_ + "/epos.sock"};
  const std::string monitor = dir_ + "/monitor.sock";
  plant_ = connect_unix(sock[0], 10, pid_);
  if (plant_ >= 0) host_ = connect_unix(sock[1], 10, pid_);
  if (host_ >= 0) epos_ = connect_unix(sock[2], 10, pid_);
  if (epos_ >= 0) monitor_ = connect_unix(monitor, 10, pid_);
  if (plant_ < 0 || host_ < 0 || epos_ < 0 || monitor_ < 0) {
    std::ifstream l(dir_ + "/qemu.log");
    std::string first;
    std::getline(l, first);
    return fail("QEMU did not start (" + o_.qemu + (first.empty() ? std::string(")") : "): " + first));
  }
  fcntl(host_, F_SETFL, fcntl(host_, F_GETFL) | O_NONBLOCK);
  fcntl(epos_, F_SETFL, fcntl(epos_, F_GETFL) | O_NONBLOCK);
  fcntl(monitor_, F_SETFL, fcntl(monitor_, F_GETFL) | O_NONBLOCK);
  return {};
}

tripod::Outcome<void> Pil::handshake() {
  // HELLO: the board's entropy and pace; then READY
  plant::Hello h;
  randombytes_buf(h.entropy, sizeof h.entropy);
  h.speed = o_.speed;
  uint8_t f[64], e[80];
  const size_t n = plant::encode_hello(h, f);
  e[0] = 0;
  const size_t m = w::cobs_encode(f, n, e + 1);
  e[m + 1] = 0;
  // again until it answers: the USART drops what comes before the firmware has enabled it
  uint8_t type = 0;
  std::vector<uint8_t> frame;
  const double timeout = o_.timeout;
  o_.timeout = 0.1;
  tripod::Outcome<void> ready = Error{Error::Code::timeout, "no frame from the firmware"};
  for (int k = 0; k < int(timeout / 0.1) && !ready; ++k) {
    if (!write_all(plant_, e, m + 2)) return fail("the plant link is down");
    ready = read_frame(&type, frame);
  }
  o_.timeout = timeout;
  if (!ready) return fail(ready.error().message);
  if (type != plant::kReady || frame.size() < 2 || frame[1] != 1)
    return fail("the firmware did not start (no key, or it refused its configuration)");
  return {};
}

tripod::Outcome<void> Pil::read_frame(uint8_t* type, std::vector<uint8_t>& frame) {
  const double end = now() + o_.timeout;
  for (;;) {
    // a whole frame already collected?
    for (size_t k = 0; k < plant_buf_.size(); ++k) {
      if (plant_buf_[k] != 0) continue;
      std::vector<uint8_t> enc(plant_buf_.begin(), plant_buf_.begin() + long(k));
      plant_buf_.erase(plant_buf_.begin(), plant_buf_.begin() + long(k) + 1);
      if (enc.empty()) {
        k = size_t(-1);
        continue;
      }
      frame.resize(enc.size());
      const size_t m = w::cobs_decode(enc.data(), enc.size(), frame.data());
      if (m == SIZE_MAX || m < 6) {
        k = size_t(-1);
        continue;
      }
      frame.resize(m);
      if (w::crc32(frame.data(), m - 4) != w::get32(frame.data() + m - 4)) {
        k = size_t(-1);
        continue;
      }
      *type = frame[0];
      return {};
    }
    // 2 ms, then QEMU's main loop woken (kick()), and again; the host's and the EPOS's lines read
    // meanwhile (drain())
    pollfd pf{plant_, POLLIN, 0};
    const int wait_ms = int(std::max(0.0, (end - now()) * 1000));
    drain();  // (the plant's bytes too: what it took is in plant_buf_, looked at above)
    if (!plant_buf_.empty() && std::find(plant_buf_.begin(), plant_buf_.end(), uint8_t(0)) != plant_buf_.end()) continue;
    if (poll(&pf, 1, std::min(wait_ms, 2)) < 0 && errno != EINTR) break;
    if (!(pf.revents & POLLIN)) kick();
    if (pf.revents & POLLIN) {
      uint8_t b[512];
      const ssize_t n = ::recv(plant_, b, sizeof b, MSG_DONTWAIT);
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
        return Error{Error::Code::link, "the firmware's plant link closed"};
      }
      if (n > 0) plant_buf_.insert(plant_buf_.end(), b, b + n);
      drain();
    } else if (now() > end) {
      return Error{Error::Code::timeout, "the firmware stopped answering (no frame for " + std::to_string(int(o_.timeout)) + " s)"};
    }
  }
  return Error{Error::Code::link, "the plant link failed"};
}

void Pil::drain() {
  uint8_t b[4096];
  ssize_t n;
  if (host_ >= 0)
    while ((n = ::read(host_, b, sizeof b)) > 0) host_rx_.insert(host_rx_.end(), b, b + n);
  if (epos_ >= 0)
    while ((n = ::read(epos_, b, sizeof b)) > 0) epos_rx_.insert(epos_rx_.end(), b, b + n);
  // and the plant's line: its frames wait in plant_buf_ for read_frame() (a STORED record of 300 bytes
  // comes in one burst between two ticks)
  if (plant_ >= 0)
    while ((n = ::recv(plant_, b, sizeof b, MSG_DONTWAIT)) > 0) plant_buf_.insert(plant_buf_.end(), b, b + n);
}

void Pil::kick() {
  // QEMU 7.2's main loop (under -icount, the processor never idle) can sleep through a USART that the
  // firmware has read and that waits for its next byte, and the lockstep then stops: an empty line to
  // its monitor wakes it, and costs nothing else
  if (monitor_ < 0) return;
  ++kicks_;
  const char nl = '\n';
  (void)::write(monitor_, &nl, 1);
  char b[512];
  while (::read(monitor_, b, sizeof b) > 0) {
  }
}

std::string Pil::where() {
  if (monitor_ < 0) return "no monitor";
  char b[4096];
  while (::read(monitor_, b, sizeof b) > 0) {
  }
  const char cmd[] = "info registers\n";
  (void)::write(monitor_, cmd, sizeof cmd - 1);
  std::string got;
  const double end = now() + 1.0;
  while (now() < end && got.find("PSR=") == std::string::npos) {
    pollfd pf{monitor_, POLLIN, 0};
    poll(&pf, 1, 20);
    ssize_t n;
    while ((n = ::read(monitor_, b, sizeof b)) > 0) got.append(b, size_t(n));
  }
  std::string out;
  for (const char* reg : {"R15=", "R14=", "R13=", "PSR="}) {
    const size_t at = got.find(reg);
    if (at != std::string::npos) out += (out.empty() ? "" : " ") + got.substr(at, std::strlen(reg) + 8);
  }
  if (!out.empty()) return "the processor at " + out;
  // the monitor is QEMU's main loop's: silent, that loop is stuck. What its threads are doing
  std::string threads;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/proc/" + std::to_string(pid_) + "/task", ec)) {
    auto line = [&](const std::string& f) {
      std::ifstream in(e.path() / f);
      std::string v;
      std::getline(in, v);
      return v;
    };
    const std::string st = line("stat"), comm = line("comm"), wchan = line("wchan");
    const size_t rp = st.rfind(')');
    const char state = rp != std::string::npos && rp + 2 < st.size() ? st[rp + 2] : '?';
    threads += (threads.empty() ? "" : ", ") + comm + " " + state + (wchan.empty() || wchan == "0" ? "" : " in " + wchan);
  }
  return "the monitor did not answer (QEMU's main loop is stuck; its threads: " + (threads.empty() ? std::string("none seen") : threads) + ")";
}

tripod::Outcome<void> Pil::step() {
  if (failure_) return *failure_;
  const double t = double(ticks_) / cfg_.rate_hz;
  if (auto ok = feed_host(); !ok) return ok;
  const auto in = sense(t);
  if (!in) return in.error();
  plant::Sensors s;
  uint8_t e[48];
  size_t m = 0;
  if (auto ok = send_sensors(*in, s, e, m); !ok) return ok;
  if (auto ok = await_outputs(s.tick, e, m); !ok) return ok;
  apply_outputs(s, t);
  if (auto ok = answer_epos(); !ok) return ok;
  count_cost();
  ++ticks_;
  return {};
}

tripod::Outcome<void> Pil::feed_host() {
  // the host link's bytes for this tick, and the firmware done reading them before the tick
  if (host_tx_.empty()) return {};
  const size_t n = std::min(host_tx_.size(), size_t(o_.host_bytes_per_tick));
  if (!write_all(host_, host_tx_.data(), n)) {
    return failed(Error::Code::link, "the host link is down");
  }
  host_tx_.erase(host_tx_.begin(), host_tx_.begin() + long(n));
  // (QEMU takes a USART's bytes one at a time, and its main loop can sleep between them: woken when
  // one has not gone in 200 us)
  const double end = now() + o_.timeout;
  int unread = 0, last = -1;
  double since = now();
  while (ioctl(host_, SIOCOUTQ, &unread) == 0 && unread > 0) {
    const double t_now = now();
    if (t_now > end) {
      return failed(Error::Code::timeout, "the firmware stopped reading its host link (" + where() + ")");
    }
    if (unread != last) last = unread, since = t_now;
    else if (t_now - since > 200e-6) kick(), since = t_now;
    drain();  // (the firmware may be writing while it reads)
    std::this_thread::sleep_for(std::chrono::microseconds(20));
  }
  return {};
}

tripod::Outcome<dcu::Inputs<float>> Pil::sense(double t) {
  // the EPOS's line: what the firmware sent it since the last tick
  drain();
  if (!epos_rx_.empty()) rig_.epos_in(epos_rx_.data(), epos_rx_.size()), epos_rx_.clear();
  auto in = rig_.read<float>(t);
  if (!in) return failed(in.error().code, in.error().message);
  return in;
}

tripod::Outcome<void> Pil::send_sensors(const dcu::Inputs<float>& in, fw::plant::Sensors& s, uint8_t (&e)[48], size_t& m) {
  s.tick = uint32_t(ticks_);
  s.diag = 0;
  for (int i = 0; i < 4; ++i) s.adc[i] = in.adc[i], s.diag |= uint8_t((in.diag_fault[i] ? 1 : 0) << i);
  uint8_t f[32];
  const size_t n = plant::encode_sensors(s, f);  // (18 bytes)
  e[0] = 0;
  m = w::cobs_encode(f, n, e + 1);
  e[m + 1] = 0;
  if (!write_all(plant_, e, m + 2)) {
    return failed(Error::Code::link, "the plant link is down");
  }
  return {};
}

tripod::Outcome<void> Pil::await_outputs(uint32_t tick, const uint8_t* e, size_t m) {
  uint8_t type = 0;
  std::vector<uint8_t> frame;
  // the answer, asking again every 0.2 s (the firmware answers a tick it has stepped again without
  // stepping it twice): QEMU's main loop can hold a USART's input back until something wakes it
  const double timeout = o_.timeout, end = now() + timeout;
  o_.timeout = 0.2;
  struct Restore {
    double& t;
    double v;
    ~Restore() { t = v; }
  } restore{o_.timeout, timeout};
  double said_at = now() + 1.0;
  for (;;) {
    if (auto got = read_frame(&type, frame); !got) {
      if (now() > said_at) {
        // a stall: where the processor is, for whoever reads the log (twice: is it moving?)
        std::fprintf(stderr, "pil: tick %llu: no answer for %.1f s; %s; %s\n", (unsigned long long)ticks_, now() - (end - timeout),
                     where().c_str(), where().c_str());
        said_at = now() + 2.0;
      }
      if (now() > end) {
        return failed(Error::Code::timeout, "the firmware stopped answering (no frame for " + std::to_string(int(timeout)) + " s; " + where() + ")");
      }
      if (got.error().code == Error::Code::link) return failed(got.error().code, got.error().message);
      ++resent_;
      if (!write_all(plant_, e, m + 2)) {
        return failed(Error::Code::link, "the plant link is down");
      }
      continue;
    }
    if (type == plant::kStopped) {
      return failed(Error::Code::fault, "the firmware stopped (a fault handler ran)");
    }
    // a configuration's record for the flash (after the last tick's outputs)
    if (type == plant::kStored && frame.size() == 1 + dcu::record::kRecordSize + 4) {
      stored_.assign(frame.begin() + 1, frame.begin() + 1 + long(dcu::record::kRecordSize));
      ++stores_;
      continue;
    }
    if (type == plant::kOutputs && plant::decode_outputs(frame.data(), frame.size(), out_) && out_.tick == tick) return {};
  }
}

void Pil::apply_outputs(const fw::plant::Sensors& s, double t) {
  // the firmware's outputs as the core gave them, for the plant and the limits' check
  dcu::Outputs<float> o;
  for (int i = 0; i < 4; ++i) {
    o.duty[i] = out_.duty[i];
    o.in_a[i] = (out_.dir >> i) & 1;
    o.in_b[i] = (out_.dir >> (4 + i)) & 1;
    o.length[i] = cfg_.adc_l0[i] + float(s.adc[i]) * cfg_.adc_scale[i];
  }
  o.turntable_target = out_.turntable_target;
  o.turntable_velocity = out_.turntable_velocity;
  o.turntable_acceleration = out_.turntable_acceleration;
  o.turntable_halt = out_.halt;
  o.status = out_.status;
  outside_ += outside_limits(cfg_, o);
  // a program starts: its noise from the seed (as the virtual DCU and simulate do)
  if ((o.status & dcu::kRunning) && !(status_ & dcu::kRunning)) rig_.reseed();
  status_ = o.status;
  rig_.apply(o, t);
}

tripod::Outcome<void> Pil::answer_epos() {
  // ... and what the drive answered within the period
  uint8_t b[64];
  size_t k;
  while ((k = rig_.epos_out(b, sizeof b)))
    if (!write_all(epos_, b, k)) {
      return failed(Error::Code::link, "the EPOS link is down");
    }
  return {};
}

void Pil::count_cost() {
  // the previous step's cost: SysTick counts the core's 168 MHz of virtual time, 2^shift ns an instruction
  if (ticks_ >= 2 && out_.cycles > 0) {
    const double per = 0.168 * double(1u << o_.icount_shift);
    const double instr = double(out_.cycles) / per, isr = double(out_.isr_cycles) / per;
    sum_ += instr, max_ = std::max(max_, instr), ++n_;
    isr_sum_ += isr, isr_max_ = std::max(isr_max_, isr);
    if (o_.keep_trace) trace_.push_back({ticks_ - 1, float(instr), float(isr), status_});
  }
}

tripod::Outcome<plant::Stats> Pil::stats() {
  uint8_t f[8], e[16];
  const size_t n = plant::encode_byte_frame(plant::kQuery, 0, f);
  e[0] = 0;
  const size_t m = w::cobs_encode(f, n, e + 1);
  e[m + 1] = 0;
  if (!write_all(plant_, e, m + 2)) return fail("the plant link is down");
  uint8_t type = 0;
  std::vector<uint8_t> frame;
  for (int k = 0; k < 100; ++k) {
    if (auto got = read_frame(&type, frame); !got) return fail(got.error().message);
    plant::Stats s;
    if (type == plant::kStats && plant::decode_stats(frame.data(), frame.size(), s)) return s;
  }
  return fail("no STATS from the firmware");
}

long Pil::host_read(uint8_t* out, size_t cap) {
  drain();
  const size_t n = std::min(cap, host_rx_.size());
  std::memcpy(out, host_rx_.data(), n);
  host_rx_.erase(host_rx_.begin(), host_rx_.begin() + long(n));
  return long(n);
}

void Pil::host_write(const uint8_t* p, size_t n) { host_tx_.insert(host_tx_.end(), p, p + n); }

}  // namespace sim
