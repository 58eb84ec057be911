#include "tests/hardening/test_certificates.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "absl/status/status.h"

namespace aeropilot::testing {
namespace {

absl::Status Run(const std::string& command) {
  const std::string full = command + " 2>&1";
  FILE* pipe = popen(full.c_str(), "r");
  if (pipe == nullptr) return absl::InternalError("cannot run: " + command);
  std::string output;
  char buffer[512];
  while (fgets(buffer, sizeof buffer, pipe) != nullptr) output += buffer;
  if (pclose(pipe) != 0) return absl::InternalError(command + "\n" + output);
  return absl::OkStatus();
}

// A P-256 CA, self-signed.
absl::Status MakeCa(const std::string& dir, const std::string& name) {
  return Run("openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 2"
             " -subj '/CN=" + name + "' -keyout '" + dir + "/" + name + ".key' -out '" + dir +
                 "/" + name + ".pem' -addext basicConstraints=critical,CA:TRUE"
                 " -addext keyUsage=critical,keyCertSign,cRLSign");
}

// A leaf certificate `name` signed by CA `ca` with the given extensions file.
absl::Status MakeLeaf(const std::string& dir, const std::string& ca, const std::string& name,
                      const std::string& extensions) {
  const std::string ext_file = dir + "/" + name + ".ext";
  std::ofstream(ext_file) << extensions << "\n";
  if (absl::Status request =
          Run("openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes"
              " -subj '/CN=" + name + "' -keyout '" + dir + "/" + name + ".key' -out '" + dir +
              "/" + name + ".csr'");
      !request.ok()) {
    return request;
  }
  return Run("openssl x509 -req -days 2 -in '" + dir + "/" + name + ".csr' -CA '" + dir + "/" +
             ca + ".pem' -CAkey '" + dir + "/" + ca + ".key' -CAcreateserial -out '" + dir + "/" +
             name + ".pem' -extfile '" + ext_file + "'");
}

}  // namespace

absl::StatusOr<TestCertificates> MakeTestCertificates() {
  std::string pattern =
      (std::filesystem::temp_directory_path() / "aeropilot-certs-XXXXXX").string();
  if (mkdtemp(pattern.data()) == nullptr) return absl::InternalError("mkdtemp failed");
  TestCertificates certs;
  const std::string dir = pattern;
  certs.dir = dir;
  const std::string server_ext =
      "subjectAltName=DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=serverAuth";
  const std::string client_ext = "extendedKeyUsage=clientAuth";
  absl::Status made = MakeCa(dir, "ca");
  if (made.ok()) made = MakeCa(dir, "rogue-ca");
  if (made.ok()) made = MakeLeaf(dir, "ca", "server", server_ext);
  if (made.ok()) made = MakeLeaf(dir, "ca", "client", client_ext);
  if (made.ok()) made = MakeLeaf(dir, "rogue-ca", "rogue-client", client_ext);
  if (!made.ok()) {
    RemoveTestCertificates(certs);
    return made;
  }
  certs.ca_pem = dir + "/ca.pem";
  certs.server_pem = dir + "/server.pem";
  certs.server_key = dir + "/server.key";
  certs.client_pem = dir + "/client.pem";
  certs.client_key = dir + "/client.key";
  certs.rogue_ca_pem = dir + "/rogue-ca.pem";
  certs.rogue_client_pem = dir + "/rogue-client.pem";
  certs.rogue_client_key = dir + "/rogue-client.key";
  return certs;
}

void RemoveTestCertificates(const TestCertificates& certs) {
  if (certs.dir.empty()) return;
  std::error_code ignored;
  std::filesystem::remove_all(certs.dir, ignored);
}

}  // namespace aeropilot::testing
