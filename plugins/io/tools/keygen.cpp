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
#include <iostream>
#include <string>

#include "furrow/cli_parse.hpp"
#include "io/curve.hpp"

int main(int argc, char** argv) {
  namespace net = furrow::io::net;
  std::string name, dir = ".";
  bool force = false;
  furrow::cli::App app(
      "furrow-keygen",
      "Writes DIR/NAME.key (the CURVE key pair, mode 0600: keep it on this machine) and\n"
      "DIR/NAME.pub (the public key: give it to the other end). docs/deploy.md.");
  app.add_option("NAME", name, "which end: station or tractor (the files' name)")
      ->required()
      ->check(furrow::cli::check([](const std::string& n) -> std::string {
        return n.find('/') == std::string::npos ? "" : "must be a name without '/', got '" + n + "'";
      }));
  app.add_option("--dir", dir, "folder to write the two files in")->type_name("DIR");
  app.add_flag("--force", force, "replace existing files");
  app.footer("Exit status: 0 on success, 1 on failure, 2 on bad usage.");
  if (const auto done = furrow::cli::parse(app, {argv + 1, argv + argc}, std::cout, std::cerr)) {
    return *done;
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
