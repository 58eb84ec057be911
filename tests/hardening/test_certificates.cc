#include "tests/hardening/test_certificates.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace aeropilot::testing {
namespace {

bool Run(const std::string& command, std::string* error) {
  const std::string full = command + " 2>&1";
  FILE* pipe = popen(full.c_str(), "r");
  if (pipe == nullptr) {
    *error = "cannot run: " + command;
    return false;
  }
  std::string output;
  char buffer[512];
  while (fgets(buffer, sizeof buffer, pipe) != nullptr) output += buffer;
  if (pclose(pipe) != 0) {
    *error = command + "\n" + output;
    return false;
  }
  return true;
}

// A P-256 CA, self-signed.
bool MakeCa(const std::string& dir, const std::string& name, std::string* error) {
  return Run("openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 2"
             " -subj '/CN=" + name + "' -keyout '" + dir + "/" + name + ".key' -out '" + dir +
                 "/" + name + ".pem' -addext basicConstraints=critical,CA:TRUE"
                 " -addext keyUsage=critical,keyCertSign,cRLSign",
             error);
}

// A leaf certificate `name` signed by CA `ca` with the given extensions file.
bool MakeLeaf(const std::string& dir, const std::string& ca, const std::string& name,
              const std::string& extensions, std::string* error) {
  const std::string ext_file = dir + "/" + name + ".ext";
  std::ofstream(ext_file) << extensions << "\n";
  return Run("openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes"
             " -subj '/CN=" + name + "' -keyout '" + dir + "/" + name + ".key' -out '" + dir +
                 "/" + name + ".csr'",
             error) &&
         Run("openssl x509 -req -days 2 -in '" + dir + "/" + name + ".csr' -CA '" + dir + "/" +
                 ca + ".pem' -CAkey '" + dir + "/" + ca + ".key' -CAcreateserial -out '" + dir +
                 "/" + name + ".pem' -extfile '" + ext_file + "'",
             error);
}

}  // namespace

bool MakeTestCertificates(TestCertificates* out, std::string* error) {
  std::string pattern =
      (std::filesystem::temp_directory_path() / "aeropilot-certs-XXXXXX").string();
  if (mkdtemp(pattern.data()) == nullptr) {
    *error = "mkdtemp failed";
    return false;
  }
  const std::string dir = pattern;
  out->dir = dir;
  const std::string server_ext =
      "subjectAltName=DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=serverAuth";
  const std::string client_ext = "extendedKeyUsage=clientAuth";
  if (!MakeCa(dir, "ca", error) || !MakeCa(dir, "rogue-ca", error) ||
      !MakeLeaf(dir, "ca", "server", server_ext, error) ||
      !MakeLeaf(dir, "ca", "client", client_ext, error) ||
      !MakeLeaf(dir, "rogue-ca", "rogue-client", client_ext, error)) {
    return false;
  }
  out->ca_pem = dir + "/ca.pem";
  out->server_pem = dir + "/server.pem";
  out->server_key = dir + "/server.key";
  out->client_pem = dir + "/client.pem";
  out->client_key = dir + "/client.key";
  out->rogue_ca_pem = dir + "/rogue-ca.pem";
  out->rogue_client_pem = dir + "/rogue-client.pem";
  out->rogue_client_key = dir + "/rogue-client.key";
  return true;
}

void RemoveTestCertificates(const TestCertificates& certs) {
  if (certs.dir.empty()) return;
  std::error_code ignored;
  std::filesystem::remove_all(certs.dir, ignored);
}

}  // namespace aeropilot::testing
