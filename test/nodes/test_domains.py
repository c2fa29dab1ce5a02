"""Domain ids for new runs avoid the domains that processes of this machine use."""

from npc_ga.launcher import domains_in_use, pick_domain_id

# /proc/net/udp rows: local address 0.0.0.0 port 0xE524 = 58660 = 7400 + 250 * 205 + 10
TABLE = """  sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid  timeout inode
 1: 00000000:E524 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 1 2 ffff 0
 2: 0100007F:1CE8 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 2 2 ffff 0
 3: 0100007F:0035 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 3 2 ffff 0
"""


def test_the_domains_of_bound_rtps_ports_are_in_use(tmp_path):
    table = tmp_path / "udp"
    table.write_text(TABLE)
    # 0x1CE8 = 7400: domain 0; port 53 is no RTPS port
    assert domains_in_use((str(table), str(tmp_path / "missing"))) == {205, 0}


def test_a_picked_domain_is_not_in_use_now(monkeypatch):
    import npc_ga.launcher as launcher

    monkeypatch.setattr(launcher, "domains_in_use", lambda: set(range(100, 233)) - {117})
    assert {pick_domain_id() for _ in range(20)} == {117}
    monkeypatch.setattr(launcher, "domains_in_use", lambda: set(range(0, 300)))
    assert 100 <= pick_domain_id() <= 232  # all taken: any one, never none
