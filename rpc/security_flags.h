// The command-line flags of server_security.h and client_security.h, the same
// names in every aeropilot binary.
#pragma once

#include <CLI/App.hpp>

#include "rpc/client_security.h"
#include "rpc/server_security.h"

namespace aeropilot::rpc {

// --tls-cert, --tls-key, --tls-client-ca, --auth-token, --auth-token-file,
// --insecure-public
// (in an option group "Security"). Cross-flag rules are checked by
// MakeServerCredentials.
void AddServerSecurityFlags(CLI::App& app, ServerSecurityOptions* options);

// --tls, --tls-ca, --tls-cert, --tls-key, --tls-server-name, --auth-token,
// --auth-token-file. `prefix` lets one binary hold two sets (e.g. "eval-"
// gives --eval-tls-ca ...); empty for the usual names.
void AddClientSecurityFlags(CLI::App& app, ClientSecurityOptions* options,
                            const std::string& prefix = "");

}  // namespace aeropilot::rpc
