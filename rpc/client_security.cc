#include "rpc/client_security.h"

#include <utility>
#include <vector>

#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>

#include "rpc/bearer_token.h"
#include "rpc/bearer_token_interceptor.h"
#include "rpc/read_text_file.h"

namespace aeropilot::rpc {

std::shared_ptr<grpc::Channel> CreateClientChannel(const std::string& target,
                                                   const ClientSecurityOptions& options,
                                                   grpc::ChannelArguments args,
                                                   std::string* error) {
  if (options.tls_cert_file.empty() != options.tls_key_file.empty()) {
    *error = options.tls_cert_file.empty() ? "--tls-cert: required with --tls-key"
                                           : "--tls-key: required with --tls-cert";
    return nullptr;
  }
  if (!options.tls_server_name.empty() && !options.uses_tls()) {
    *error = "--tls-server-name: only meaningful with TLS (--tls or --tls-ca)";
    return nullptr;
  }
  std::string token;
  if (!LoadBearerToken(options.auth_token, options.auth_token_file, &token, error)) {
    return nullptr;
  }

  std::shared_ptr<grpc::ChannelCredentials> credentials;
  if (options.uses_tls()) {
    grpc::SslCredentialsOptions ssl;
    if (!options.tls_ca_file.empty() &&
        !ReadTextFile(options.tls_ca_file, "--tls-ca", &ssl.pem_root_certs, error)) {
      return nullptr;
    }
    if (!options.tls_cert_file.empty() &&
        (!ReadTextFile(options.tls_cert_file, "--tls-cert", &ssl.pem_cert_chain, error) ||
         !ReadTextFile(options.tls_key_file, "--tls-key", &ssl.pem_private_key, error))) {
      return nullptr;
    }
    credentials = grpc::SslCredentials(ssl);
    if (!options.tls_server_name.empty()) {
      args.SetSslTargetNameOverride(options.tls_server_name);
    }
  } else {
    credentials = grpc::InsecureChannelCredentials();
  }

  if (token.empty()) return grpc::CreateCustomChannel(target, credentials, args);
  std::vector<std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(std::make_unique<BearerTokenInterceptorFactory>(std::move(token)));
  return grpc::experimental::CreateCustomChannelWithInterceptors(target, credentials, args,
                                                                 std::move(interceptors));
}

}  // namespace aeropilot::rpc
