// The set-up the TLS / token tests share: a gtest fixture whose test suite
// makes one set of throw-away certificates (test_certificates.h) before its
// first test and removes them after its last, plus the security options of a
// TLS server with the test server certificate and of a client trusting the CA.
#pragma once

#include <string>

#include <gtest/gtest.h>

#include "rpc/client_security.h"
#include "rpc/server_security.h"
#include "tests/hardening/test_certificates.h"

namespace aeropilot::testing {

class CertificateTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    absl::StatusOr<TestCertificates> made = MakeTestCertificates();
    ASSERT_TRUE(made.ok()) << made.status();
    certs_ = new TestCertificates(*std::move(made));
  }
  static void TearDownTestSuite() {
    if (certs_ == nullptr) return;
    RemoveTestCertificates(*certs_);
    delete certs_;
    certs_ = nullptr;
  }

  // TLS with the test server certificate (localhost / 127.0.0.1), no token.
  static rpc::ServerSecurityOptions TlsServer() {
    rpc::ServerSecurityOptions options;
    options.tls_cert_file = certs_->server_pem;
    options.tls_key_file = certs_->server_key;
    return options;
  }
  // A TLS client trusting the test CA, no client certificate, no token.
  static rpc::ClientSecurityOptions TlsClient() {
    rpc::ClientSecurityOptions options;
    options.tls_ca_file = certs_->ca_pem;
    return options;
  }

  static inline TestCertificates* certs_ = nullptr;
};

}  // namespace aeropilot::testing
