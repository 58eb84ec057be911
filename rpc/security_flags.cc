#include "rpc/security_flags.h"

#include <CLI/CLI.hpp>

namespace aeropilot::rpc {

void AddServerSecurityFlags(CLI::App& app, ServerSecurityOptions* options) {
  CLI::App* group = app.add_option_group("Security", "TLS, mTLS and bearer-token access control");
  group->add_option("--tls-cert", options->tls_cert_file,
                    "PEM server certificate chain; with --tls-key serves TLS only");
  group->add_option("--tls-key", options->tls_key_file, "PEM private key of --tls-cert");
  group->add_option("--tls-client-ca", options->tls_client_ca_file,
                    "PEM CA bundle: require client certificates signed by it (mTLS)");
  group->add_option("--auth-token", options->auth_token,
                    "Bearer token required on every RPC except grpc.health.v1 (visible in ps: "
                    "prefer --auth-token-file)");
  group->add_option("--auth-token-file", options->auth_token_file,
                    "File holding the bearer token (surrounding whitespace ignored)");
  group->add_flag("--insecure-public", options->insecure_public,
                  "Allow plaintext without a token on an address other hosts can reach "
                  "(refused otherwise; logged as a warning)");
}

void AddClientSecurityFlags(CLI::App& app, ClientSecurityOptions* options,
                            const std::string& prefix) {
  const std::string p = "--" + prefix;
  CLI::App* group = app.add_option_group(prefix.empty() ? "Security" : prefix + "security",
                                         "TLS, mTLS and bearer token of the server connection");
  group->add_flag(p + "tls", options->tls, "Connect with TLS, verifying against the system roots");
  group->add_option(p + "tls-ca", options->tls_ca_file,
                    "PEM CA bundle the server certificate must chain to (implies TLS)");
  group->add_option(p + "tls-cert", options->tls_cert_file,
                    "PEM client certificate for mTLS (implies TLS)");
  group->add_option(p + "tls-key", options->tls_key_file, "PEM private key of the client certificate");
  group->add_option(p + "tls-server-name", options->tls_server_name,
                    "Name expected in the server certificate (default: the target's host)");
  group->add_option(p + "auth-token", options->auth_token,
                    "Bearer token sent on every RPC (visible in ps: prefer the file form)");
  group->add_option(p + "auth-token-file", options->auth_token_file,
                    "File holding the bearer token (surrounding whitespace ignored)");
}

}  // namespace aeropilot::rpc
