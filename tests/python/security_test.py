"""TLS, mTLS and the bearer token from the Python client (issue 4, access control):
a server started with --tls-cert/--tls-key[/--tls-client-ca] and --auth-token
serves a client with the right ClientSecurity and refuses the others."""
import subprocess

import grpc
import numpy as np
import pytest

import aeropilot
from aeropilot import ClientSecurity

from conftest import SERVER, ServerProcess

TOKEN = "aeropilot-test-token-0123456789"
GAINS = np.array([1.2, 0.01, 5.0, -0.25])


def server_has_security_flags():
    if not SERVER.exists():
        return False
    done = subprocess.run([str(SERVER), "--help"], capture_output=True, text=True, timeout=30)
    return "--auth-token" in done.stdout + done.stderr and "--tls-cert" in done.stdout + done.stderr


def make_certificates(directory):
    """A CA, a server certificate for localhost / 127.0.0.1 and a client certificate
    signed by it, and an unrelated CA (openssl, at test time)."""
    def run(*args):
        subprocess.run(["openssl", *args], cwd=directory, check=True, capture_output=True)

    key = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    for ca in ("ca", "rogue_ca"):
        run("req", "-x509", *key, "-keyout", f"{ca}.key", "-out", f"{ca}.pem", "-days", "1",
            "-subj", f"/CN=aeropilot {ca}")
    (directory / "server.ext").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
    (directory / "client.ext").write_text("extendedKeyUsage=clientAuth\n")
    for name in ("server", "client"):
        run("req", *key, "-keyout", f"{name}.key", "-out", f"{name}.csr", "-subj", f"/CN={name}")
        run("x509", "-req", "-in", f"{name}.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
            "-CAcreateserial", "-out", f"{name}.pem", "-days", "1", "-extfile", f"{name}.ext")
    return {name: str(directory / name) for name in
            ("ca.pem", "rogue_ca.pem", "server.pem", "server.key", "client.pem", "client.key")}


@pytest.fixture(scope="module")
def secure():
    if not SERVER.exists():
        pytest.skip(f"{SERVER} not built (set AEROPILOT_BIN_DIR to the directory holding it)")
    if not server_has_security_flags():
        pytest.skip("this aeropilot-env-server has no --tls-cert/--auth-token flags yet")
    return True


@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    return make_certificates(tmp_path_factory.mktemp("certs"))


def serving(proc):
    try:
        yield proc.target
    finally:
        assert proc.stop() == 0, "".join(proc.output)


@pytest.fixture(scope="module")
def token_server(secure):
    yield from serving(ServerProcess(["--auth-token", TOKEN]))


@pytest.fixture(scope="module")
def tls_server(secure, certs):
    yield from serving(ServerProcess(["--tls-cert", certs["server.pem"], "--tls-key",
                                      certs["server.key"], "--auth-token", TOKEN]))


@pytest.fixture(scope="module")
def mtls_server(secure, certs):
    yield from serving(ServerProcess(["--tls-cert", certs["server.pem"], "--tls-key",
                                      certs["server.key"], "--tls-client-ca", certs["ca.pem"]]))


def fly_a_little(target, security, transport="unary"):
    with aeropilot.AirframeEnv(target, transport=transport, security=security) as env:
        env.reset(seed=0, options={"alpha0_deg": 0.0, "mach0": 3.0, "h0_m": 10000.0})
        return env.step(GAINS)[1]


@pytest.mark.parametrize("transport", ["unary", "session"])
def test_token_server_serves_the_right_token(token_server, transport):
    assert fly_a_little(token_server, ClientSecurity(auth_token=TOKEN), transport) < 0.0
    with aeropilot.VectorAirframeEnv(token_server, 4, security=ClientSecurity(auth_token=TOKEN)) as venv:
        venv.reset(seed=0)
        assert venv.step(np.tile(GAINS, (4, 1)))[0].shape == (4, 3)
    assert aeropilot.get_spec(token_server, security=ClientSecurity(auth_token=TOKEN)).dt > 0


def test_token_file(token_server, tmp_path):
    path = tmp_path / "token"
    path.write_text(TOKEN + "\n")
    assert fly_a_little(token_server, ClientSecurity(auth_token_file=str(path))) < 0.0


@pytest.mark.parametrize("security, why", [
    (None, "missing"),
    (ClientSecurity(auth_token="not-the-right-token-at-all"), "invalid"),
])
def test_token_server_refuses_others(token_server, security, why):
    with pytest.raises(aeropilot.EnvError) as err:
        aeropilot.AirframeEnv(token_server, security=security)
    assert err.value.code == grpc.StatusCode.UNAUTHENTICATED
    assert why in err.value.message


def test_tls_server(tls_server, certs):
    good = ClientSecurity(tls_ca=certs["ca.pem"], auth_token=TOKEN)
    assert fly_a_little(tls_server, good) < 0.0
    assert fly_a_little(tls_server, good, "session") < 0.0
    named = ClientSecurity(tls_ca=certs["ca.pem"], tls_server_name="localhost", auth_token=TOKEN)
    assert fly_a_little(tls_server, named) < 0.0
    for bad in (ClientSecurity(auth_token=TOKEN),                              # plaintext
                ClientSecurity(tls_ca=certs["rogue_ca.pem"], auth_token=TOKEN)):  # wrong CA
        with pytest.raises(aeropilot.EnvError) as err:
            aeropilot.AirframeEnv(tls_server, security=bad, timeout=5.0)
        assert err.value.code == grpc.StatusCode.UNAVAILABLE


def test_mtls_server_needs_a_client_certificate(mtls_server, certs):
    with_cert = ClientSecurity(tls_ca=certs["ca.pem"], tls_cert=certs["client.pem"],
                               tls_key=certs["client.key"])
    assert fly_a_little(mtls_server, with_cert) < 0.0
    with pytest.raises(aeropilot.EnvError) as err:
        aeropilot.AirframeEnv(mtls_server, security=ClientSecurity(tls_ca=certs["ca.pem"]),
                              timeout=5.0)
    assert err.value.code == grpc.StatusCode.UNAVAILABLE


@pytest.mark.parametrize("security, field", [
    (ClientSecurity(tls_cert="client.pem"), "tls_key"),
    (ClientSecurity(tls_key="client.key"), "tls_cert"),
    (ClientSecurity(tls_server_name="localhost"), "tls_server_name"),
    (ClientSecurity(auth_token="short"), "auth_token"),
    (ClientSecurity(auth_token="has a space in the middle"), "auth_token"),
    (ClientSecurity(auth_token=TOKEN, auth_token_file="/nonexistent"), "auth_token_file"),
    (ClientSecurity(auth_token_file="/nonexistent/token"), "auth_token_file"),
    (ClientSecurity(tls_ca="/nonexistent/ca.pem"), "tls_ca"),
    ("token", "security"),
])
def test_bad_security_settings_name_the_field(security, field):
    with pytest.raises(ValueError, match=field):
        aeropilot.AirframeEnv("127.0.0.1:1", security=security)
