"""The gRPC channel to an aeropilot server: plaintext or TLS (optionally mTLS),
with an optional bearer token on every call. Same settings and rules as the
C++ clients' --tls, --tls-ca, --tls-cert, --tls-key, --tls-server-name,
--auth-token and --auth-token-file flags (rpc/client_security.h)."""
import collections
import dataclasses
import typing

import grpc

from aeropilot.v1 import env_pb2_grpc

# Large vector batches exceed gRPC's 4 MiB default; the server enforces its own limit.
# A Step is not idempotent, so no retry policy may reach the channel from DNS: with the
# resolver's service config off, gRPC re-sends a call only transparently, when it never
# reached the server (docs/protocol.md, "When a step counts").
_CHANNEL_OPTIONS = [
    ("grpc.max_receive_message_length", -1),
    ("grpc.max_send_message_length", -1),
    ("grpc.service_config_disable_resolution", 1),
]
_TOKEN_MIN, _TOKEN_MAX = 16, 4096  # rpc/bearer_token.h


@dataclasses.dataclass(frozen=True)
class ClientSecurity:
    """How to reach a server that uses TLS and/or a bearer token.

    tls: TLS with the system roots (implied by tls_ca or tls_cert).
    tls_ca: PEM CA bundle file the server certificate must chain to.
    tls_cert, tls_key: PEM client certificate and key files (mTLS), both or neither.
    tls_server_name: expected name in the server certificate (default: the target host).
    auth_token / auth_token_file: the bearer token, inline or from a file (at most one).
    """
    tls: bool = False
    tls_ca: typing.Optional[str] = None
    tls_cert: typing.Optional[str] = None
    tls_key: typing.Optional[str] = None
    tls_server_name: typing.Optional[str] = None
    auth_token: typing.Optional[str] = None
    auth_token_file: typing.Optional[str] = None

    def uses_tls(self):
        return bool(self.tls or self.tls_ca or self.tls_cert)

    def token(self):
        """The bearer token (None if none); ValueError naming the field if unusable."""
        if self.auth_token and self.auth_token_file:
            raise ValueError("auth_token_file: give either auth_token or auth_token_file, not both")
        field, token = "auth_token", self.auth_token
        if self.auth_token_file:
            field, token = "auth_token_file", _read(self.auth_token_file, "auth_token_file").strip()
        if not token:
            return None
        if not _TOKEN_MIN <= len(token) <= _TOKEN_MAX:
            raise ValueError(f"{field}: the token must be {_TOKEN_MIN} to {_TOKEN_MAX} characters, "
                             f"got {len(token)}")
        if not all(33 <= ord(c) <= 126 for c in token):
            raise ValueError(f"{field}: the token must be visible ASCII without spaces")
        return token


def _read(path, field):
    try:
        with open(path, "rb") as f:
            return f.read().decode("ascii") if field == "auth_token_file" else f.read()
    except OSError as error:
        raise ValueError(f"{field}: cannot read {path!r}: {error.strerror}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{field}: {path!r} is not ASCII text") from None


class _CallDetails(collections.namedtuple(
        "_CallDetails", ("method", "timeout", "metadata", "credentials", "wait_for_ready",
                         "compression")), grpc.ClientCallDetails):
    pass


class _BearerToken(grpc.UnaryUnaryClientInterceptor, grpc.UnaryStreamClientInterceptor,
                   grpc.StreamUnaryClientInterceptor, grpc.StreamStreamClientInterceptor):
    """Adds "authorization: Bearer <token>" to every call."""

    def __init__(self, token):
        self._header = ("authorization", f"Bearer {token}")

    def _details(self, d):
        metadata = list(d.metadata or []) + [self._header]
        return _CallDetails(d.method, d.timeout, metadata, d.credentials,
                            getattr(d, "wait_for_ready", None), getattr(d, "compression", None))

    def intercept_unary_unary(self, continuation, details, request):
        return continuation(self._details(details), request)

    def intercept_unary_stream(self, continuation, details, request):
        return continuation(self._details(details), request)

    def intercept_stream_unary(self, continuation, details, requests):
        return continuation(self._details(details), requests)

    def intercept_stream_stream(self, continuation, details, requests):
        return continuation(self._details(details), requests)


def open_channel(target, security=None):
    """A channel to ``target``; ``security`` a ClientSecurity (None: plaintext, no token).
    Does not connect: a TLS or token mismatch is the first call's error
    (UNAVAILABLE for a failed handshake, UNAUTHENTICATED for the token)."""
    security = security or ClientSecurity()
    if not isinstance(security, ClientSecurity):
        raise ValueError(f"security: expected an aeropilot.ClientSecurity, got {type(security).__name__}")
    if bool(security.tls_cert) != bool(security.tls_key):
        raise ValueError("tls_cert: required with tls_key" if not security.tls_cert
                         else "tls_key: required with tls_cert")
    if security.tls_server_name and not security.uses_tls():
        raise ValueError("tls_server_name: only meaningful with TLS (tls or tls_ca)")
    token = security.token()
    options = list(_CHANNEL_OPTIONS)
    if security.uses_tls():
        credentials = grpc.ssl_channel_credentials(
            root_certificates=_read(security.tls_ca, "tls_ca") if security.tls_ca else None,
            private_key=_read(security.tls_key, "tls_key") if security.tls_key else None,
            certificate_chain=_read(security.tls_cert, "tls_cert") if security.tls_cert else None)
        if security.tls_server_name:
            options.append(("grpc.ssl_target_name_override", security.tls_server_name))
        channel = grpc.secure_channel(target, credentials, options=options)
    else:
        channel = grpc.insecure_channel(target, options=options)
    if token:
        channel = grpc.intercept_channel(channel, _BearerToken(token))
    return channel


def env_stub(channel):
    return env_pb2_grpc.EnvServiceStub(channel)
