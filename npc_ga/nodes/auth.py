"""Authenticated runs: an HMAC-SHA256 on every genome batch, evaluation batch and heartbeat.

The Fast DDS of the PyPI wheels has no DDS Security, so the guarantee is the
application's: a coordinator and its workers share a secret (NPC_GA_SECRET_FILE,
a file holding it, or NPC_GA_SECRET, the secret itself). Each message of these
types ends in `uint64 nonce` and `uint8[] mac`. The sender serializes the message
with an empty mac, whose CDR then ends in the empty sequence's 4-byte length,
and replaces those 4 bytes by the length 32 and the HMAC of everything before
them. The receiver checks the HMAC on the bytes as they arrive, before it
deserializes anything. The key is the secret bound to the run
(HMAC(secret, "npc_ga/run/" + run id)), so a message of one run never passes in
another, and the nonce (nanoseconds, increasing per sender) lets a receiver
refuse a replayed one.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import struct
import threading
import time
from pathlib import Path

from npc_ga.errors import ConfigError

SECRET_FILE_ENV = "NPC_GA_SECRET_FILE"  # noqa: S105 - the name of a variable, not a secret
SECRET_ENV = "NPC_GA_SECRET"  # noqa: S105 - the name of a variable, not a secret
MIN_SECRET_BYTES = 16
MAC_BYTES = 32
_CDR_LE = b"\x00\x01"  # the encapsulation of little-endian CDR, as rmw writes it
_EMPTY = struct.pack("<I", 0)
_TRAILER = struct.pack("<I", MAC_BYTES)


def load_secret(env=None) -> bytes | None:
    """Return the run secret from the environment, or None where none is set (runs are then open).

    Raises:
        ConfigError: the file cannot be read, or the secret is shorter than MIN_SECRET_BYTES.
    """
    env = os.environ if env is None else env
    path = env.get(SECRET_FILE_ENV, "")
    if path:
        try:
            secret = Path(path).read_bytes().strip()
        except OSError as exc:
            raise ConfigError(SECRET_FILE_ENV, path, f"a readable file ({exc.strerror or exc})") from None
        name = SECRET_FILE_ENV
    elif env.get(SECRET_ENV, ""):
        secret, name = env[SECRET_ENV].encode("utf8"), SECRET_ENV
    else:
        return None
    if len(secret) < MIN_SECRET_BYTES:
        raise ConfigError(name, f"{len(secret)} bytes", f"a secret of at least {MIN_SECRET_BYTES} bytes")
    return secret


class RunAuth:
    """Signs and checks the messages of one run.

    Args:
        secret: the shared secret.
        run_id: the run whose messages these are.
    """

    def __init__(self, secret: bytes, run_id: str):
        self._key = hmac.new(secret, b"npc_ga/run/" + run_id.encode("utf8"), hashlib.sha256).digest()
        self._last = 0
        self._lock = threading.Lock()  # a worker's heartbeats come from a thread of their own
        self.cpu_seconds = 0.0  # CPU time spent computing HMACs, to sign and to check: the cost of authentication

    def nonce(self) -> int:
        """Return this sender's next nonce: the wall clock in ns, always above the last one given."""
        with self._lock:
            self._last = max(self._last + 1, time.time_ns())
            return self._last

    def signed(self, msg) -> bytes:
        """Return message `msg` (a type whose last fields are nonce and mac) serialized and signed."""
        from rclpy.serialization import serialize_message

        msg.nonce = self.nonce()
        msg.mac = []
        return self.sign(serialize_message(msg))

    def sign(self, cdr: bytes) -> bytes:
        """Return the serialized message `cdr` (its mac empty, its last field) with its HMAC as the mac.

        Raises:
            ValueError: `cdr` does not end in an empty sequence (a message whose last field is not mac).
        """
        if not cdr.endswith(_EMPTY) or not cdr.startswith(_CDR_LE):
            raise ValueError("the message to sign must be little-endian CDR ending in its empty mac")
        started = time.thread_time()
        body = cdr[: -len(_EMPTY)]
        signed = body + _TRAILER + hmac.new(self._key, body, hashlib.sha256).digest()
        self._spent(started)
        return signed

    def verify(self, data: bytes) -> bool:
        """Return whether serialized `data` carries this run's valid HMAC (checked before deserializing)."""
        started = time.thread_time()
        data = bytes(data)
        if len(data) < 4 + len(_TRAILER) + MAC_BYTES or not data.startswith(_CDR_LE):
            return False
        body, trailer, mac = data[: -MAC_BYTES - 4], data[-MAC_BYTES - 4 : -MAC_BYTES], data[-MAC_BYTES:]
        valid = trailer == _TRAILER and hmac.compare_digest(hmac.new(self._key, body, hashlib.sha256).digest(), mac)
        self._spent(started)
        return valid

    def _spent(self, started: float) -> None:
        with self._lock:
            self.cpu_seconds += time.thread_time() - started


def publish(pub, msg, auth: RunAuth | None) -> None:
    """Publish `msg` on `pub`: signed in an authenticated run (`auth`), as it is in an open one."""
    pub.publish(msg if auth is None else auth.signed(msg))


def publish_cdr(pub, write, auth: RunAuth | None) -> int:
    """Publish the CDR that `write(nonce)` returns (a message written directly, its mac empty) on
    `pub`, with the sender's next nonce and signed in an authenticated run; return its bytes."""
    data = write(0 if auth is None else auth.nonce())
    data = data if auth is None else auth.sign(data)
    pub.publish(data)
    return len(data)


class NonceWindow:
    """The newest nonce accepted from each sender: an older or equal one is a replay."""

    def __init__(self, senders: int = 4096):
        self._last: dict = {}
        self._senders = senders

    def fresh(self, sender: str, nonce: int) -> bool:
        """Return whether `nonce` is newer than any accepted from `sender`, and note it if it is."""
        if nonce <= self._last.get(sender, 0):
            return False
        if sender not in self._last and len(self._last) >= self._senders:
            self._last.pop(next(iter(self._last)))
        self._last[sender] = nonce
        return True
