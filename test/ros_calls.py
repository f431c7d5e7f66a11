"""Calling a std_srvs/Trigger service from a test node until it succeeds.

Fast DDS may drop the answer to a call made right after discovery ("failed to send response
(timeout)"); the services called here are idempotent, so an unanswered call is made again.
"""

import time

from std_srvs.srv import Trigger

ANSWER_TIMEOUT = 2.0
"""Wall seconds to wait for one answer before calling again."""


def call_until_success(node, executor, service, timeout=60.0):
    """Call ``service`` until it answers success; fails the test after ``timeout`` s."""
    client = node.create_client(Trigger, service)
    deadline = time.monotonic() + timeout
    message = 'no answer'
    try:
        while time.monotonic() < deadline:
            if client.service_is_ready():
                future = client.call_async(Trigger.Request())
                end = time.monotonic() + ANSWER_TIMEOUT
                while not future.done() and time.monotonic() < end:
                    executor.spin_once(timeout_sec=0.02)
                if future.done() and future.result().success:
                    return
                if future.done():
                    message = future.result().message
                else:
                    client.remove_pending_request(future)
            executor.spin_once(timeout_sec=0.05)
        raise AssertionError(f'{service} did not succeed within {timeout:g} s: {message}')
    finally:
        node.destroy_client(client)
