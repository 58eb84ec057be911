// Throw-away X.509 material for the TLS tests, made at test time with the
// openssl command line tool (Debian's openssl): a CA, a server certificate for
// localhost / 127.0.0.1 and a client certificate signed by that CA, plus a
// second, unrelated CA with its own client certificate (the impostor).
#pragma once

#include <string>

#include "absl/status/statusor.h"

namespace aeropilot::testing {

struct TestCertificates {
  std::string dir;  // temporary directory holding the files below
  std::string ca_pem, server_pem, server_key, client_pem, client_key;
  std::string rogue_ca_pem, rogue_client_pem, rogue_client_key;
};

// Creates the files in a fresh temporary directory. INTERNAL when a step
// fails, its message the failing command and its output (the directory made
// so far is removed).
absl::StatusOr<TestCertificates> MakeTestCertificates();

// Removes the directory made by MakeTestCertificates.
void RemoveTestCertificates(const TestCertificates& certs);

}  // namespace aeropilot::testing
