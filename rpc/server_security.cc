#include "rpc/server_security.h"

#include <grpcpp/security/server_credentials.h>

#include "rpc/bearer_token.h"
#include "rpc/read_text_file.h"

namespace aeropilot::rpc {
namespace {

bool LooksLikePem(const std::string& contents) {
  return contents.find("-----BEGIN ") != std::string::npos;
}

bool ReadPem(const std::string& path, const std::string& field, std::string* contents,
             std::string* error) {
  if (!ReadTextFile(path, field, contents, error)) return false;
  if (!LooksLikePem(*contents)) {
    *error = field + ": '" + path + "' is not PEM (no '-----BEGIN' line)";
    return false;
  }
  return true;
}

bool IsUnixAddress(const std::string& address) {
  return address.rfind("unix:", 0) == 0 || address.rfind("unix-abstract:", 0) == 0;
}

}  // namespace

bool IsLoopbackAddress(const std::string& address) {
  if (IsUnixAddress(address)) return true;
  std::string host = address;
  const size_t colon = address.rfind(':');
  if (colon != std::string::npos && address.find(']') == std::string::npos &&
      address.find(':') == colon) {
    host = address.substr(0, colon);  // "host:port"
  } else if (!address.empty() && address.front() == '[') {
    host = address.substr(1, address.find(']') - 1);  // "[v6]:port"
  }
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

std::shared_ptr<grpc::ServerCredentials> MakeServerCredentials(
    const ServerSecurityOptions& options, const std::string& address, std::string* error) {
  if (options.tls_cert_file.empty() != options.tls_key_file.empty()) {
    *error = options.tls_cert_file.empty() ? "--tls-cert: required with --tls-key"
                                           : "--tls-key: required with --tls-cert";
    return nullptr;
  }
  if (!options.tls_client_ca_file.empty() && !options.tls()) {
    *error = "--tls-client-ca: needs --tls-cert and --tls-key (mTLS is TLS plus client "
             "certificates)";
    return nullptr;
  }
  std::string token;
  if (!LoadBearerToken(options.auth_token, options.auth_token_file, &token, error)) {
    return nullptr;
  }

  std::shared_ptr<grpc::ServerCredentials> credentials;
  if (options.tls()) {
    grpc::SslServerCredentialsOptions ssl;
    grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
    if (!ReadPem(options.tls_key_file, "--tls-key", &pair.private_key, error) ||
        !ReadPem(options.tls_cert_file, "--tls-cert", &pair.cert_chain, error)) {
      return nullptr;
    }
    ssl.pem_key_cert_pairs.push_back(std::move(pair));
    if (!options.tls_client_ca_file.empty()) {
      if (!ReadPem(options.tls_client_ca_file, "--tls-client-ca", &ssl.pem_root_certs, error)) {
        return nullptr;
      }
      ssl.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
    }
    credentials = grpc::SslServerCredentials(ssl);
  } else if (!token.empty()) {
    if (!IsLoopbackAddress(address)) {
      *error = "--auth-token: a token without TLS would cross the network in clear text; on '" +
               address + "' add --tls-cert/--tls-key, or listen on 127.0.0.1";
      return nullptr;
    }
    // Local credentials carry no handshake (plaintext clients connect as
    // before) but, unlike insecure ones, run an AuthMetadataProcessor; they
    // also refuse peers that are not on this host.
    credentials = grpc::experimental::LocalServerCredentials(IsUnixAddress(address) ? UDS
                                                                                    : LOCAL_TCP);
  } else {
    return grpc::InsecureServerCredentials();
  }
  if (credentials == nullptr) {
    *error = "--tls-cert: gRPC could not build server credentials";
    return nullptr;
  }
  if (!token.empty()) {
    credentials->SetAuthMetadataProcessor(
        std::make_shared<BearerTokenProcessor>(token, options.open_methods));
  }
  return credentials;
}

std::string DescribeServerSecurity(const ServerSecurityOptions& options) {
  std::string out = !options.tls()                       ? "plaintext"
                    : options.tls_client_ca_file.empty() ? "TLS"
                                                         : "TLS with client certificates (mTLS)";
  if (!options.auth_token.empty() || !options.auth_token_file.empty()) {
    out += ", bearer token on every RPC but health";
  }
  return out;
}

}  // namespace aeropilot::rpc
