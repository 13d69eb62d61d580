// SPDX-License-Identifier: Apache-2.0
#include "io/curve.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace furrow::io::net {

namespace fs = std::filesystem;

namespace {

bool valid_z85_key(const std::string& z85) {
  if (z85.size() != 40) return false;
  std::uint8_t bin[32];
  return zmq_z85_decode(bin, z85.c_str()) != nullptr;
}

// `key = "value"` (quotes optional); false for other lines.
bool parse_assignment(const std::string& line, std::string* key, std::string* value) {
  const auto eq = line.find('=');
  if (eq == std::string::npos) return false;
  auto trim = [](std::string s) {
    const auto a = s.find_first_not_of(" \t\r");
    const auto b = s.find_last_not_of(" \t\r");
    return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
  };
  *key = trim(line.substr(0, eq));
  std::string v = trim(line.substr(eq + 1));
  if (v.size() >= 2 && v.front() == '"' && v.back() == '"') v = v.substr(1, v.size() - 2);
  *value = v;
  return true;
}

// Calls `line(number, key, value)` for every `key = "value"` line of `path`, skipping blanks and
// # comments; a line of another form is an error naming the file and line.
template <class F>
bool for_each_assignment(const std::string& path, const char* expected, std::string* error,
                         F line) {
  std::ifstream in(path);
  if (!in) {
    if (error) *error = "cannot read '" + path + "'";
    return false;
  }
  std::string text;
  int n = 0;
  while (std::getline(in, text)) {
    ++n;
    const auto first = text.find_first_not_of(" \t\r");
    if (first == std::string::npos || text[first] == '#') continue;
    std::string key, value;
    if (!parse_assignment(text, &key, &value)) {
      if (error) *error = path + ":" + std::to_string(n) + ": expected " + expected;
      return false;
    }
    if (!line(n, key, value)) return false;
  }
  return true;
}

}  // namespace

bool curve_available() { return zmq_has("curve") != 0; }

bool generate_keys(CurveKeys* keys, std::string* error) {
  char pub[41] = {}, sec[41] = {};
  if (zmq_curve_keypair(pub, sec) != 0) {
    if (error) *error = std::string("zmq_curve_keypair failed: ") + zmq_strerror(zmq_errno());
    return false;
  }
  keys->public_key = pub;
  keys->secret_key = sec;
  return true;
}

bool read_key_file(const std::string& path, bool need_secret, CurveKeys* keys,
                   std::string* error) {
  CurveKeys k;
  const bool ok = for_each_assignment(
      path, "public = \"...\" or secret = \"...\"", error,
      [&](int n, const std::string& key, const std::string& value) {
        if (key != "public" && key != "secret") {
          if (error) *error = path + ":" + std::to_string(n) + ": expected public = or secret =";
          return false;
        }
        if (!valid_z85_key(value)) {
          if (error) *error = path + ":" + std::to_string(n) + ": not a 40-character Z85 CURVE key";
          return false;
        }
        (key == "public" ? k.public_key : k.secret_key) = value;
        return true;
      });
  if (!ok) return false;
  if (k.public_key.empty()) {
    if (error) *error = "key file '" + path + "' has no public key";
    return false;
  }
  if (need_secret && k.secret_key.empty()) {
    if (error) {
      *error = "key file '" + path + "' has no secret key (a .pub file? give the .key that " +
               "furrow-keygen wrote)";
    }
    return false;
  }
  if (need_secret) {
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0 && (st.st_mode & 077) != 0) {
      char mode[8];
      std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
      if (error) {
        *error = "key file '" + path + "' holds a secret key but is readable by others (mode " +
                 mode + "): chmod 600 '" + path + "'";
      }
      return false;
    }
  }
  *keys = k;
  return true;
}

bool write_key_files(const std::string& dir, const std::string& name, const CurveKeys& keys,
                     bool force, std::string* error) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  const fs::path key = fs::path(dir) / (name + ".key");
  const fs::path pub = fs::path(dir) / (name + ".pub");
  for (const fs::path& p : {key, pub}) {
    if (!force && fs::exists(p)) {
      if (error) *error = "'" + p.string() + "' exists (give --force to replace it)";
      return false;
    }
  }
  auto write = [&](const fs::path& p, const std::string& text, mode_t mode) {
    const fs::path tmp = p.string() + ".partial";
    fs::remove(tmp, ec);
    {
      // Created with the final mode, so the secret is never readable by others, not even briefly.
      const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
      if (fd < 0) {
        if (error) *error = "cannot write '" + tmp.string() + "': " + std::strerror(errno);
        return false;
      }
      const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
      ::fchmod(fd, mode);
      ::close(fd);
      if (!ok) {
        if (error) *error = "cannot write '" + tmp.string() + "'";
        return false;
      }
    }
    fs::rename(tmp, p, ec);
    if (ec) {
      if (error) *error = "cannot rename '" + tmp.string() + "': " + ec.message();
      return false;
    }
    return true;
  };
  const std::string head = "# Furrow CURVE key";
  return write(key,
               head + " pair of " + name +
                   " (ZeroMQ Z85), written by furrow-keygen. Secret: keep it mode 0600.\n"
                   "public = \"" + keys.public_key + "\"\nsecret = \"" + keys.secret_key + "\"\n",
               0600) &&
         write(pub,
               head + " of " + name + " (ZeroMQ Z85, public), written by furrow-keygen.\n" +
                   "public = \"" + keys.public_key + "\"\n",
               0644);
}

bool read_authorized_keys(const std::string& path, std::vector<std::string>* keys,
                          std::string* error) {
  std::vector<fs::path> files;
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    for (const auto& e : fs::directory_iterator(path, ec)) {
      if (e.path().extension() == ".pub") files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
  } else {
    files.push_back(path);
  }
  keys->clear();
  for (const fs::path& f : files) {
    const std::string name = f.string();
    const bool ok = for_each_assignment(
        name, "public = \"...\" (a .pub file from furrow-keygen)", error,
        [&](int n, const std::string& key, const std::string& value) {
          if (key != "public") {
            if (error) {
              *error = name + ":" + std::to_string(n) +
                       ": expected public = \"...\" (a .pub file; never a secret key)";
            }
            return false;
          }
          if (!valid_z85_key(value)) {
            if (error) *error = name + ":" + std::to_string(n) + ": not a 40-character Z85 CURVE key";
            return false;
          }
          keys->push_back(value);
          return true;
        });
    if (!ok) return false;
  }
  if (keys->empty()) {
    if (error) *error = "authorized keys '" + path + "': no public key found";
    return false;
  }
  return true;
}

bool is_local_endpoint(const std::string& e) {
  if (e.rfind("ipc://", 0) == 0 || e.rfind("inproc://", 0) == 0) return true;
  if (e.rfind("tcp://", 0) != 0) return false;
  std::string hostport = e.substr(6);
  // A connect may name a source: "tcp://src;dst"; judge the destination.
  if (const auto semi = hostport.find(';'); semi != std::string::npos) hostport = hostport.substr(semi + 1);
  const auto colon = hostport.rfind(':');
  std::string host = colon == std::string::npos ? hostport : hostport.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  return host == "localhost" || host == "lo" || host == "::1" || host.rfind("127.", 0) == 0;
}

bool binds_every_interface(const std::string& e) {
  if (e.rfind("tcp://", 0) != 0) return false;
  const std::string hostport = e.substr(6);
  const auto colon = hostport.rfind(':');
  const std::string host = colon == std::string::npos ? hostport : hostport.substr(0, colon);
  return host == "*" || host == "0.0.0.0" || host == "[::]" || host == "::" || host.empty();
}

// ---- ZAP -----------------------------------------------------------------------------------------

ZapHandler::ZapHandler(zmq::context_t& context, std::vector<std::string> allowed_z85)
    : socket_(context, zmq::socket_type::rep) {
  for (const auto& z : allowed_z85) {
    std::string bin(32, '\0');
    if (zmq_z85_decode(reinterpret_cast<std::uint8_t*>(bin.data()), z.c_str())) allowed_.push_back(bin);
  }
  socket_.set(zmq::sockopt::linger, 0);
  socket_.bind("inproc://zeromq.zap.01");
  thread_ = std::thread([this] { loop(); });
}

ZapHandler::~ZapHandler() {
  quit_ = true;
  if (thread_.joinable()) thread_.join();
}

std::vector<std::string> ZapHandler::take_rejections() {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::string> out;
  out.swap(rejections_);
  return out;
}

void ZapHandler::loop() {
  while (!quit_) {
    zmq::pollitem_t item{static_cast<void*>(socket_), 0, ZMQ_POLLIN, 0};
    try {
      if (zmq::poll(&item, 1, std::chrono::milliseconds(50)) <= 0) continue;
      // version, request id, domain, address, routing id, mechanism, credentials...
      std::vector<zmq::message_t> parts;
      for (;;) {
        zmq::message_t m;
        if (!socket_.recv(m, zmq::recv_flags::dontwait)) break;
        const bool more = m.more();
        parts.push_back(std::move(m));
        if (!more || parts.size() > 16) break;
      }
      if (parts.size() < 6) continue;
      const std::string mechanism = parts[5].to_string();
      const std::string address = parts[3].to_string();
      bool ok = false;
      std::string key_z85 = "?";
      if (mechanism == "CURVE" && parts.size() >= 7 && parts[6].size() == 32) {
        const std::string key = parts[6].to_string();
        ok = std::find(allowed_.begin(), allowed_.end(), key) != allowed_.end();
        char z[41] = {};
        zmq_z85_encode(z, reinterpret_cast<const std::uint8_t*>(key.data()), 32);
        key_z85 = z;
      }
      (ok ? accepted_ : rejected_)++;
      if (!ok) {
        std::lock_guard<std::mutex> lock(mu_);
        if (rejections_.size() < 16) rejections_.push_back(address + " (key " + key_z85 + ")");
      }
      const std::string status = ok ? "200" : "400";
      socket_.send(zmq::buffer(std::string("1.0")), zmq::send_flags::sndmore);
      socket_.send(parts[1], zmq::send_flags::sndmore);
      socket_.send(zmq::buffer(status), zmq::send_flags::sndmore);
      socket_.send(zmq::buffer(std::string(ok ? "OK" : "key not authorized")),
                   zmq::send_flags::sndmore);
      socket_.send(zmq::buffer(std::string()), zmq::send_flags::sndmore);  // user id
      socket_.send(zmq::buffer(std::string()), zmq::send_flags::none);     // metadata
    } catch (const zmq::error_t&) {
      // EINTR, or the context terminating: look at quit_ again.
    }
  }
}

// ---- handshake monitor ---------------------------------------------------------------------------

HandshakeMonitor::HandshakeMonitor(zmq::context_t& context, zmq::socket_t& socket,
                                   const std::string& name)
    : pair_(context, zmq::socket_type::pair) {
  const std::string ep = "inproc://furrow-monitor-" + name;
  const int events = ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL | ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL |
                     ZMQ_EVENT_HANDSHAKE_FAILED_AUTH | ZMQ_EVENT_HANDSHAKE_SUCCEEDED |
                     ZMQ_EVENT_DISCONNECTED;
  if (zmq_socket_monitor(static_cast<void*>(socket), ep.c_str(), events) != 0) {
    throw zmq::error_t();
  }
  pair_.set(zmq::sockopt::linger, 0);
  pair_.connect(ep);
}

std::vector<std::string> HandshakeMonitor::poll() {
  std::vector<std::string> failed;
  for (;;) {
    zmq::message_t head, addr;
    if (!pair_.recv(head, zmq::recv_flags::dontwait)) break;
    if (head.more()) (void)pair_.recv(addr, zmq::recv_flags::dontwait);
    if (head.size() < 6) continue;
    std::uint16_t event = 0;
    std::memcpy(&event, head.data(), 2);
    switch (event) {
      case ZMQ_EVENT_HANDSHAKE_SUCCEEDED:
        ++successes_;
        break;
      case ZMQ_EVENT_DISCONNECTED:
        ++disconnects_;
        break;
      default:
        ++failures_;
        failed.push_back(addr.to_string());
        break;
    }
  }
  return failed;
}

}  // namespace furrow::io::net
