"""The camera monitor asks who you are: a token on every control and stream, HTTPS with the take's certificates."""

from __future__ import annotations

import json
import ssl

import httpx
import numpy as np
import pytest

from stargazer.session.monitor.server import MonitorServer
from stargazer.session.nodes import security

TOKEN = "s3cret-token-0123456789"
#: every route that shows the take or steers it: (method, path)
GUARDED = [("GET", ""), ("GET", "state"), ("GET", "frame.jpg"), ("GET", "events"), ("POST", "control")]


def call(mon, method, path, client=None, **kw):
    c = client or httpx
    if path == "events":  # a stream: look at its status only
        with c.stream(method, mon.url + path, timeout=5, **kw) as r:
            return r.status_code
    if method == "POST":
        kw.setdefault("headers", {})["Content-Type"] = "application/json"
        kw["content"] = json.dumps({"kind": "pause"})
    return c.request(method, mon.url + path, timeout=5, **kw).status_code


def test_a_monitor_off_loopback_makes_a_token_and_one_on_loopback_needs_none():
    assert MonitorServer(host="0.0.0.0").token and len(MonitorServer(host="0.0.0.0").token) >= 16
    assert MonitorServer(host="192.168.1.20").token != MonitorServer(host="192.168.1.20").token
    assert MonitorServer(host="127.0.0.1").token is None and MonitorServer(host="localhost").token is None
    assert MonitorServer(host="0.0.0.0", token=TOKEN).token == TOKEN
    import socket

    mon = MonitorServer(host="0.0.0.0", port=8080, token=TOKEN)
    assert mon.login_url == f"http://{socket.gethostname()}:8080/?token={TOKEN}" and TOKEN not in mon.url
    with pytest.raises(ValueError, match="16 characters"):
        MonitorServer(token="short")


def test_without_the_token_every_control_and_stream_is_refused():
    mon = MonitorServer(port=0, token=TOKEN).start()
    try:
        mon.publish("frame", np.full((36, 64, 3), 200, np.uint8))
        for method, path in GUARDED:
            assert call(mon, method, path) == 401, path
            assert call(mon, method, path, headers={"Authorization": "Bearer wrong-token-0123456789"}) == 403, path
            assert call(mon, method, path, params={"token": "x" + TOKEN}) == 403, path
        assert mon.controls() == []  # nothing refused reached the session
        assert mon.refused == {"unauthorized": len(GUARDED), "forbidden": 2 * len(GUARDED)}
        assert httpx.get(mon.url + "static/monitor.js").status_code == 200  # the page's code is public
        # with it: the bearer header, or the link the monitor prints (which sets the page's cookie)
        auth = {"Authorization": f"Bearer {TOKEN}"}
        for method, path in GUARDED:
            assert call(mon, method, path, headers=auth) == 200, path
        assert mon.login_url == mon.url + f"?token={TOKEN}"
        with httpx.Client() as browser:
            r = browser.get(mon.login_url)
            assert r.status_code == 200 and "Stargazer" in r.text
            assert "HttpOnly" in r.headers["set-cookie"] and "SameSite=Strict" in r.headers["set-cookie"]
            for method, path in GUARDED:  # the page's own requests carry only the cookie
                assert call(mon, method, path, client=browser) == 200, path
        assert [c.kind for c in mon.controls()] == ["pause", "pause"]
    finally:
        mon.stop()


def test_https_with_the_takes_certificates_and_a_self_signed_one(tmp_path):
    security.init(tmp_path / "certs")
    cred = security.load(tmp_path / "certs", "monitor")
    mon = MonitorServer(port=0, token=TOKEN, tls=(str(cred.cert), str(cred.key))).start()
    try:
        assert mon.url.startswith("https://127.0.0.1:")
        ctx = ssl.create_default_context(cafile=str(cred.ca))  # the take's CA verifies the monitor's name too
        assert httpx.get(mon.url + "state", verify=ctx).status_code == 401
        r = httpx.get(mon.url + "state", verify=ctx, headers={"Authorization": f"Bearer {TOKEN}"})
        assert r.status_code == 200 and "tree" in r.json()
        with pytest.raises(httpx.ConnectError):  # a client that does not know the CA refuses the server
            httpx.get(mon.url + "state", verify=ssl.create_default_context())
        with pytest.raises(httpx.RemoteProtocolError):  # and plain HTTP gets no answer
            httpx.get(mon.url.replace("https", "http") + "state")
        # the page's own controls: same origin under https
        r = httpx.post(mon.url + "control", verify=ctx, content=json.dumps({"kind": "step"}),
                       headers={"Authorization": f"Bearer {TOKEN}", "Content-Type": "application/json",
                                "Origin": mon.url.rstrip("/")})
        assert r.status_code == 200
    finally:
        mon.stop()
    cert, key = security.self_signed(tmp_path, hosts=("127.0.0.1",))
    with MonitorServer(port=0, tls=(str(cert), str(key))) as mon:
        assert httpx.get(mon.url + "state", verify=ssl.create_default_context(cafile=str(cert))).status_code == 200
