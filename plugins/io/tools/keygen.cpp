// SPDX-License-Identifier: Apache-2.0
// furrow-keygen: a ZeroMQ CURVE key pair for one end of the station-tractor link (docs/deploy.md).
//
//   furrow-keygen station --dir /etc/furrow/keys     # station.key (secret, 0600) + station.pub
//   furrow-keygen tractor --dir /etc/furrow/keys     # tractor.key + tractor.pub
//
// Each machine keeps its own NAME.key and gets the other's NAME.pub: the station's io.publish
// takes curve_key: station.key and curve_clients: tractor.pub; the tractor's io.subscribe takes
// curve_key: tractor.key and curve_server_key: station.pub. Existing files are never replaced
// without --force. Exit status 0 on success, 1 on failure, 2 on bad usage.
#include <cstdio>
#include <cstring>
#include <string>

#include "io/curve.hpp"

int main(int argc, char** argv) {
  namespace net = furrow::io::net;
  std::string name, dir = ".";
  bool force = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::printf(
          "usage: furrow-keygen NAME [--dir DIR] [--force]\n"
          "Writes DIR/NAME.key (the CURVE key pair, mode 0600: keep it on this machine) and\n"
          "DIR/NAME.pub (the public key: give it to the other end). docs/deploy.md.\n");
      return 0;
    }
    if (a == "--force") {
      force = true;
    } else if (a == "--dir" && i + 1 < argc) {
      dir = argv[++i];
    } else if (!a.empty() && a[0] != '-' && name.empty()) {
      name = a;
    } else {
      std::fprintf(stderr, "furrow-keygen: unexpected argument '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (name.empty() || name.find('/') != std::string::npos) {
    std::fprintf(stderr, "usage: furrow-keygen NAME [--dir DIR] [--force]\n");
    return 2;
  }
  if (!net::curve_available()) {
    std::fprintf(stderr, "furrow-keygen: this libzmq has no CURVE support\n");
    return 1;
  }
  net::CurveKeys keys;
  std::string error;
  if (!net::generate_keys(&keys, &error) ||
      !net::write_key_files(dir, name, keys, force, &error)) {
    std::fprintf(stderr, "furrow-keygen: %s\n", error.c_str());
    return 1;
  }
  std::printf("%s/%s.key (secret, mode 0600) and %s/%s.pub (public key %s)\n", dir.c_str(),
              name.c_str(), dir.c_str(), name.c_str(), keys.public_key.c_str());
  return 0;
}
