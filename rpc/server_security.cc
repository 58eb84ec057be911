#include "rpc/server_security.h"

#include <grpcpp/security/server_credentials.h>

#include "absl/status/status.h"

#include "rpc/bearer_token.h"
#include "rpc/listener.h"
#include "rpc/read_text_file.h"

namespace aeropilot::rpc {
namespace {

bool LooksLikePem(const std::string& contents) {
  return contents.find("-----BEGIN ") != std::string::npos;
}

absl::StatusOr<std::string> ReadPem(const std::string& path, const std::string& field) {
  absl::StatusOr<std::string> contents = ReadTextFile(path, field);
  if (contents.ok() && !LooksLikePem(*contents)) {
    return absl::InvalidArgumentError(field + ": '" + path + "' is not PEM (no '-----BEGIN' line)");
  }
  return contents;
}

bool IsUnixAddress(const std::string& address) {
  return IsUnixSocketAddress(address) || address.rfind("unix-abstract:", 0) == 0;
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

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(
    const ServerSecurityOptions& options, const std::string& address) {
  if (options.tls_cert_file.empty() != options.tls_key_file.empty()) {
    return absl::InvalidArgumentError(options.tls_cert_file.empty()
                                          ? "--tls-cert: required with --tls-key"
                                          : "--tls-key: required with --tls-cert");
  }
  if (!options.tls_client_ca_file.empty() && !options.tls()) {
    return absl::InvalidArgumentError(
        "--tls-client-ca: needs --tls-cert and --tls-key (mTLS is TLS plus client "
        "certificates)");
  }
  absl::StatusOr<std::string> token = LoadBearerToken(options.auth_token, options.auth_token_file);
  if (!token.ok()) return token.status();

  std::shared_ptr<grpc::ServerCredentials> credentials;
  if (options.tls()) {
    grpc::SslServerCredentialsOptions ssl;
    absl::StatusOr<std::string> key = ReadPem(options.tls_key_file, "--tls-key");
    if (!key.ok()) return key.status();
    absl::StatusOr<std::string> cert = ReadPem(options.tls_cert_file, "--tls-cert");
    if (!cert.ok()) return cert.status();
    grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
    pair.private_key = *std::move(key);
    pair.cert_chain = *std::move(cert);
    ssl.pem_key_cert_pairs.push_back(std::move(pair));
    if (!options.tls_client_ca_file.empty()) {
      absl::StatusOr<std::string> client_ca =
          ReadPem(options.tls_client_ca_file, "--tls-client-ca");
      if (!client_ca.ok()) return client_ca.status();
      ssl.pem_root_certs = *std::move(client_ca);
      ssl.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
    }
    credentials = grpc::SslServerCredentials(ssl);
  } else if (!token->empty()) {
    if (!IsLoopbackAddress(address)) {
      return absl::InvalidArgumentError(
          "--auth-token: a token without TLS would cross the network in clear text; on '" +
          address + "' add --tls-cert/--tls-key, or listen on 127.0.0.1");
    }
    // Local credentials carry no handshake (plaintext clients connect as
    // before) but, unlike insecure ones, run an AuthMetadataProcessor; they
    // also refuse peers that are not on this host.
    credentials = grpc::experimental::LocalServerCredentials(IsUnixAddress(address) ? UDS
                                                                                    : LOCAL_TCP);
  } else {
    if (!IsLoopbackAddress(address) && !options.insecure_public) {
      return absl::InvalidArgumentError(
          "--address: '" + address +
          "' is reachable from other hosts, and without TLS or a token anyone who reaches it "
          "can run and read episodes and load the server; add --tls-cert/--tls-key with "
          "--auth-token-file (docs/security.md), listen on 127.0.0.1, or pass "
          "--insecure-public to accept that exposure");
    }
    return grpc::InsecureServerCredentials();
  }
  if (credentials == nullptr) {
    return absl::InvalidArgumentError("--tls-cert: gRPC could not build server credentials");
  }
  if (!token->empty()) {
    credentials->SetAuthMetadataProcessor(
        std::make_shared<BearerTokenProcessor>(*token, options.open_methods));
  }
  return credentials;
}

std::string ExposureWarning(const ServerSecurityOptions& options, const std::string& address) {
  const bool token = !options.auth_token.empty() || !options.auth_token_file.empty();
  if (IsLoopbackAddress(address) || token || !options.tls_client_ca_file.empty()) return "";
  if (!options.tls()) {
    return "INSECURE: " + address +
           " is plaintext without a token (--insecure-public): anyone who can reach it can run "
           "and read episodes, and watch or tamper with the traffic";
  }
  return "EXPOSED: " + address +
         " has TLS but neither a token nor client certificates: anyone who can reach it can "
         "call every method";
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
