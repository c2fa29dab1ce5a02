"""Authenticated runs: the HMAC of a serialized message, checked on its bytes; the secret; replays."""

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from npc_ga.errors import ConfigError
from npc_ga.nodes import cdr
from npc_ga.nodes.auth import SECRET_ENV, SECRET_FILE_ENV, NonceWindow, RunAuth, load_secret, publish_cdr
from npc_ga_msgs.msg import Evaluation, EvaluationBatch, GenomeBatch, GenomeRef, WorkerStatus

SECRET = b"0123456789abcdef-secret"


def batch():
    return EvaluationBatch(
        evaluations=[Evaluation(run_id="r1", generation=3, individual=i, worker="w1", fitness=1.5) for i in range(3)],
        episodes=[0, 1, 0],
    )


@pytest.mark.parametrize(
    "msg",
    [batch(), GenomeBatch(revoked=[GenomeRef(run_id="r1", generation=1)]), WorkerStatus(name="w1", run_id="r1")],
)
def test_a_signed_message_verifies_and_still_deserializes(msg):
    auth = RunAuth(SECRET, "r1")
    data = auth.signed(msg)
    assert auth.verify(data)
    back = deserialize_message(data, type(msg))
    assert len(back.mac) == 32 and back.nonce > 0
    back.mac, back.nonce = [], 0
    msg.mac, msg.nonce = [], 0
    assert serialize_message(back) == serialize_message(msg)


def test_a_changed_byte_another_run_another_secret_or_no_mac_fails():
    auth = RunAuth(SECRET, "r1")
    data = auth.signed(batch())
    for k in (4, len(data) // 2, len(data) - 40, len(data) - 1):
        forged = bytearray(data)
        forged[k] ^= 0x01
        assert not auth.verify(bytes(forged)), k
    assert not RunAuth(SECRET, "r2").verify(data)
    assert not RunAuth(SECRET + b"x", "r1").verify(data)
    assert not auth.verify(serialize_message(batch()))  # unsigned: an empty mac
    assert not auth.verify(data[:-1]) and not auth.verify(b"") and not auth.verify(b"\x00\x01\x00\x00")


def test_nonces_increase_and_a_replay_is_refused():
    auth = RunAuth(SECRET, "r1")
    nonces = [auth.nonce() for _ in range(1000)]
    assert nonces == sorted(set(nonces))
    window = NonceWindow(senders=2)
    assert window.fresh("w1", 5) and window.fresh("w1", 6)
    assert not window.fresh("w1", 6) and not window.fresh("w1", 1)
    assert window.fresh("w2", 1) and window.fresh("w3", 1)  # the oldest sender is forgotten, not refused


def test_the_secret_comes_from_a_file_or_the_environment(tmp_path):
    assert load_secret({}) is None
    path = tmp_path / "key"
    path.write_bytes(SECRET + b"\n")
    assert load_secret({SECRET_FILE_ENV: str(path)}) == SECRET
    assert load_secret({SECRET_ENV: SECRET.decode()}) == SECRET
    with pytest.raises(ConfigError, match=f"{SECRET_FILE_ENV}.*readable file"):
        load_secret({SECRET_FILE_ENV: str(tmp_path / "missing")})
    with pytest.raises(ConfigError, match=f"{SECRET_ENV}.*at least 16 bytes"):
        load_secret({SECRET_ENV: "short"})


def test_the_cpu_time_of_its_hmacs_is_counted_for_signing_and_checking():
    auth = RunAuth(SECRET, "r1")
    assert auth.cpu_seconds == 0.0
    big = serialize_message(GenomeBatch(revoked=[GenomeRef(run_id="r1", generation=g) for g in range(1000)]))
    for _ in range(200):
        data = auth.sign(big)
    after_signing = auth.cpu_seconds
    assert after_signing > 0.0
    for _ in range(200):
        assert auth.verify(data)
    assert auth.cpu_seconds > after_signing


def test_cdr_written_directly_is_published_with_the_next_nonce_and_signed():
    class Sent(list):
        publish = list.append  # what a publisher was given, in order

    fields = [cdr.EvaluationFields("r1", 3, i, "w1", 0, 1.5, 0.5, 7, 0, "fall", 0.1, 0.0) for i in range(3)]

    def write(nonce):
        return cdr.evaluation_batch_bytes(fields, [0, 1, 0], nonce)

    auth, sent = RunAuth(SECRET, "r1"), Sent()
    sizes = [publish_cdr(sent, write, auth) for _ in range(2)]
    assert sizes == [len(d) for d in sent] and all(auth.verify(d) for d in sent)
    first, second = (deserialize_message(d, EvaluationBatch) for d in sent)
    assert 0 < first.nonce < second.nonce and len(first.mac) == 32
    publish_cdr(sent, write, None)
    open_run = deserialize_message(sent[-1], EvaluationBatch)
    assert open_run.nonce == 0 and len(open_run.mac) == 0 and not auth.verify(sent[-1])
