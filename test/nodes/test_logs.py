# Lines written by NodeLog in a process of its own, whose console format shows every
# field of the record: rcutils reads the format once, when logging starts.
LOGGING_PROCESS = """
import time
import rclpy
from rclpy.logging import LoggingSeverity
from npc_ga.nodes.logs import NodeLog

rclpy.init()
node = rclpy.create_node("logs_probe")
log = NodeLog(node.get_logger())

def say():
    return log.info("hello")

def flood():
    written = []
    for i in range(5):
        written.append(log.warning(f"bad {i}", every=60.0))
    return written

def other_site():
    return log.warning("another kind", every=60.0)

def expiring():
    first = log.warning("short", every=0.05)
    time.sleep(0.1)
    return first, log.warning("short again", every=0.05)

print("said", say(), flush=True)
print("flood", flood(), flush=True)
print("other", other_site(), flush=True)
print("expiring", expiring(), flush=True)
print("debug", log.debug("hidden"), flush=True)
node.get_logger().set_level(LoggingSeverity.DEBUG)
print("debug", log.debug("shown"), flush=True)
print("error", log.error("broken"), flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def line_of(text: str) -> str:
    """The line number in LOGGING_PROCESS (as `python -c` counts) of the first line holding `text`."""
    return str(next(i for i, line in enumerate(LOGGING_PROCESS.splitlines(), start=1) if text in line))


def test_node_log_writes_rclpy_records_throttled_per_call_site(run_in_own_process):
    out, err = run_in_own_process(
        LOGGING_PROCESS, RCUTILS_CONSOLE_OUTPUT_FORMAT="{severity}|{name}|{function_name}|{line_number}|{message}"
    )
    returned = out.splitlines()
    records = [line.split("|") for line in err.splitlines() if line.count("|") == 4]
    assert returned == [
        "said True",
        "flood [True, False, False, False, False]",
        "other True",
        "expiring (True, True)",
        "debug False",
        "debug True",
        "error True",
    ]
    # severity, the node's logger name, and the caller's function and line, as rclpy writes them
    assert records == [
        ["INFO", "logs_probe", "say", line_of('log.info("hello")'), "hello"],
        ["WARN", "logs_probe", "flood", line_of("bad {i}"), "bad 0"],
        ["WARN", "logs_probe", "other_site", line_of("another kind"), "another kind"],
        ["WARN", "logs_probe", "expiring", line_of('"short"'), "short"],
        ["WARN", "logs_probe", "expiring", line_of("short again"), "short again"],
        ["DEBUG", "logs_probe", "<module>", line_of('"shown"'), "shown"],
        ["ERROR", "logs_probe", "<module>", line_of('"broken"'), "broken"],
    ]
