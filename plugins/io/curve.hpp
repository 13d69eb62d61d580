// SPDX-License-Identifier: Apache-2.0
#pragma once
// Peer trust for io.publish / io.subscribe (docs/network.md, docs/deploy.md): ZeroMQ CURVE keys,
// which endpoints stay on this machine, and the ZAP handler through which a publisher admits only
// the subscribers whose public keys it was given.
//
// Key files are written by `furrow-keygen NAME` (plugins/io/tools/keygen.cpp):
//   NAME.key  # Furrow CURVE key pair ...        NAME.pub  # Furrow CURVE public key ...
//             public = "<40 Z85 characters>"               public = "<40 Z85 characters>"
//             secret = "<40 Z85 characters>"
// A .key file must be readable by its owner only (like an ssh key); the loader refuses others.
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <zmq.hpp>

namespace furrow::io::net {

// ZMQ_MAXMSGSIZE of sockets that only ever receive a few bytes (subscriptions, clock-sync
// requests and replies): ZeroMQ applies the bound to its handshake commands too (a CURVE INITIATE
// with metadata is a few hundred bytes), so it cannot be the message size itself.
constexpr std::int64_t kMinMessageBound = 4096;

struct CurveKeys {
  std::string public_key;  // Z85, 40 characters
  std::string secret_key;  // Z85, 40 characters; empty in a .pub file
};

// True when libzmq was built with CURVE (libsodium); Debian's libzmq5 is.
bool curve_available();
// A new key pair (zmq_curve_keypair).
bool generate_keys(CurveKeys* keys, std::string* error);
// Reads NAME.key (need_secret) or NAME.pub. Errors name the file and line.
bool read_key_file(const std::string& path, bool need_secret, CurveKeys* keys, std::string* error);
// Writes DIR/NAME.key (0600) and DIR/NAME.pub (0644); refuses to overwrite unless `force`.
bool write_key_files(const std::string& dir, const std::string& name, const CurveKeys& keys,
                     bool force, std::string* error);
// The public keys a publisher admits: every `public = "..."` line of `path`, or of every *.pub
// file when `path` is a folder. At least one.
bool read_authorized_keys(const std::string& path, std::vector<std::string>* keys,
                          std::string* error);

// ipc://, inproc:// and tcp:// on a loopback host (127.x.x.x, localhost, ::1, the interface lo).
bool is_local_endpoint(const std::string& endpoint);
// tcp://*:..., tcp://0.0.0.0:..., tcp://[::]:...: every network interface.
bool binds_every_interface(const std::string& endpoint);

// ZeroMQ's authentication protocol (ZAP, RFC 27) for one context: a thread answering on
// inproc://zeromq.zap.01, admitting CURVE clients whose public key is in the list. Must exist
// before the sockets it guards accept connections. Counts are thread-safe; rejections are kept
// (bounded) for the node to report from its own thread.
class ZapHandler {
 public:
  ZapHandler(zmq::context_t& context, std::vector<std::string> allowed_z85);
  ~ZapHandler();
  ZapHandler(const ZapHandler&) = delete;
  ZapHandler& operator=(const ZapHandler&) = delete;

  std::int64_t accepted() const { return accepted_; }
  std::int64_t rejected() const { return rejected_; }
  // "ADDRESS (key Z85)" of rejections not yet taken, oldest first.
  std::vector<std::string> take_rejections();

 private:
  void loop();

  zmq::socket_t socket_;
  std::vector<std::string> allowed_;  // 32-byte binary keys
  std::atomic<bool> quit_{false};
  std::atomic<std::int64_t> accepted_{0}, rejected_{0};
  std::mutex mu_;
  std::vector<std::string> rejections_;
  std::thread thread_;
};

// Handshake events of one socket (zmq_socket_monitor), polled by its owner: how many handshakes
// failed (a peer without the expected key, or one that refused ours) and succeeded.
class HandshakeMonitor {
 public:
  HandshakeMonitor(zmq::context_t& context, zmq::socket_t& socket, const std::string& name);
  // Reads the pending events; returns the endpoints of failed handshakes since the last call.
  std::vector<std::string> poll();
  std::int64_t failures() const { return failures_; }
  std::int64_t successes() const { return successes_; }
  std::int64_t disconnects() const { return disconnects_; }
  void* handle() { return static_cast<void*>(pair_); }

 private:
  zmq::socket_t pair_;
  std::int64_t failures_ = 0, successes_ = 0, disconnects_ = 0;
};

}  // namespace furrow::io::net
