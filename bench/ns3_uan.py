#!/usr/bin/env python3
"""The static workload of `shoal bench --ns3` in ns-3's UAN module, timed.

N moored nodes broadcast a payload every max(1, N/4) s (node i first at i·period/N, rounded to
Shoal's 0.1 s tick, as Shoal's launcher spreads them), for 1000 s: UanHelper with UanPhyGen
(one FSK mode), UanMacAloha (send at once; a packet handed while the PHY transmits is
dropped), UanPropModelThorp, UanNoiseModelDefault, ConstantPositionMobilityModel. Airtime in
UanPhyGen is (payload + UanHeaderCommon's 3 bytes)·8 / bit rate with no preamble, so Shoal's
side uses the same bit rate, `header_bits = 24`, no preamble and its payload padded to the
same size (`min_payload_bytes`).

Only `Simulator::Run` is timed (the bindings compile on first import, about 7 s, and the set-up
is C++ compiled by cppyy, not timed). Prints one JSON line:
{"nodes", "duration_s", "period_s", "run_wall_s", "sent", "received", ...}.

    bench/ns3_uan.py --setup           # create bench/.venv with PyPI ns3 3.44 (once)
    bench/.venv/bin/python bench/ns3_uan.py --nodes 32
"""

import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(HERE, ".venv")
NS3_VERSION = "3.44.post0"

# The workload's fixed parameters, shared with `shoal bench --ns3` (src/bench.rs).
TICK_S = 0.1
BITRATE_BPS = 5000
CARRIER_HZ = 25000
BANDWIDTH_HZ = 5000
SOURCE_LEVEL_DB = 180.0
SPACING_M = 100.0

# No #include: `from ns import ns` has included every module's headers (including them again
# makes cling run ns-3's static initialisers twice).
CPP = r"""
namespace shoalbench
{
using namespace ns3;

static uint64_t g_sent = 0;
static uint64_t g_received = 0;
static uint32_t g_payload = 0;

bool OnReceive(Ptr<NetDevice>, Ptr<const Packet>, uint16_t, const Address&)
{
    ++g_received;
    return true;
}

void Broadcast(Ptr<NetDevice> dev, double period_s, double end_s)
{
    dev->Send(Create<Packet>(g_payload), dev->GetBroadcast(), 0);
    ++g_sent;
    if (Simulator::Now().GetSeconds() + period_s < end_s - 1e-9)
    {
        Simulator::Schedule(Seconds(period_s), &Broadcast, dev, period_s, end_s);
    }
}

// N nodes on a square grid `spacing_m` apart; node i first broadcasts at i·period/N rounded
// to `tick_s`.
void Setup(uint32_t n, double period_s, double duration_s, uint32_t payload_bytes,
           uint32_t bitrate_bps, uint32_t carrier_hz, uint32_t bandwidth_hz,
           double source_level_db, double spacing_m, double tick_s)
{
    g_payload = payload_bytes;
    NodeContainer nodes;
    nodes.Create(n);
    Ptr<ListPositionAllocator> pos = CreateObject<ListPositionAllocator>();
    uint32_t side = (uint32_t)std::ceil(std::sqrt((double)n));
    for (uint32_t i = 0; i < n; ++i)
    {
        pos->Add(Vector(spacing_m * (i % side), spacing_m * (i / side), 0.0));
    }
    MobilityHelper mobility;
    mobility.SetPositionAllocator(pos);
    mobility.SetMobilityModel("ns3::ConstantPositionMobilityModel");
    mobility.Install(nodes);

    UanModesList modes;
    modes.AppendMode(UanTxModeFactory::CreateMode(UanTxMode::FSK, bitrate_bps, bitrate_bps,
                                                  carrier_hz, bandwidth_hz, 2, "FSK"));
    UanHelper uan;
    uan.SetPhy("ns3::UanPhyGen", "SupportedModes", UanModesListValue(modes),
               "TxPower", DoubleValue(source_level_db));
    uan.SetMac("ns3::UanMacAloha");
    Ptr<UanChannel> channel = CreateObject<UanChannel>();
    channel->SetPropagationModel(CreateObject<UanPropModelThorp>());
    channel->SetNoiseModel(CreateObject<UanNoiseModelDefault>());
    NetDeviceContainer devices = uan.Install(nodes, channel);
    for (uint32_t i = 0; i < n; ++i)
    {
        Ptr<NetDevice> d = devices.Get(i);
        d->SetReceiveCallback(MakeCallback(&OnReceive));
        double phase = std::round((i * period_s / n) / tick_s) * tick_s;
        Simulator::Schedule(Seconds(phase), &Broadcast, d, period_s, duration_s);
    }
    Simulator::Stop(Seconds(duration_s));
}

void Reset() { g_sent = 0; g_received = 0; }
uint64_t Sent() { return g_sent; }
uint64_t Received() { return g_received; }
}
"""


def setup_venv():
    """Create bench/.venv with ns3 from PyPI (pip, once)."""
    if not os.path.exists(os.path.join(VENV, "bin", "python")):
        subprocess.check_call([sys.executable, "-m", "venv", VENV])
    subprocess.check_call(
        [os.path.join(VENV, "bin", "pip"), "install", "-q", f"ns3=={NS3_VERSION}"]
    )
    print(f"ns3 {NS3_VERSION} in {VENV}")


def period_s(n):
    return max(1.0, n / 4.0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--setup", action="store_true", help="create bench/.venv with ns3 and exit")
    ap.add_argument("--nodes", type=int, default=4, help="number of static nodes")
    ap.add_argument("--duration", type=float, default=1000.0, help="simulated time, s")
    ap.add_argument(
        "--payload-bytes", type=int, default=64, help="payload of each broadcast, bytes"
    )
    ap.add_argument("--bitrate", type=int, default=BITRATE_BPS, help="FSK bit rate, bit/s")
    ap.add_argument(
        "--repeat", type=int, default=1,
        help="runs of the workload in this process (built afresh each time); the fastest is printed",
    )
    a = ap.parse_args()
    if a.setup:
        setup_venv()
        return 0
    if (a.nodes < 1 or a.duration <= 0 or not 0 < a.payload_bytes <= 1024 or a.bitrate <= 0
            or a.repeat < 1):
        print("ns3_uan.py: --nodes >= 1, --duration > 0, --payload-bytes 1..1024, --bitrate > 0,"
              " --repeat >= 1", file=sys.stderr)
        return 2
    try:
        t0 = time.perf_counter()
        from ns import ns  # noqa: the bindings compile here on first use
        import cppyy
    except ImportError as e:
        print(f"ns3_uan.py: {e}: run `{sys.argv[0]} --setup` and use {VENV}/bin/python",
              file=sys.stderr)
        return 1
    cppyy.cppdef(CPP)
    sb = cppyy.gbl.shoalbench
    import_s = time.perf_counter() - t0
    p = period_s(a.nodes)
    runs = []
    for _ in range(a.repeat):
        sb.Reset()
        sb.Setup(a.nodes, p, a.duration, a.payload_bytes, a.bitrate, CARRIER_HZ, BANDWIDTH_HZ,
                 SOURCE_LEVEL_DB, SPACING_M, TICK_S)
        t0 = time.perf_counter()
        ns.Simulator.Run()
        runs.append((time.perf_counter() - t0, int(sb.Sent()), int(sb.Received())))
        ns.Simulator.Destroy()
    run_s, sent, received = min(runs)
    if len({r[1:] for r in runs}) != 1:
        print(f"ns3_uan.py: repetitions differ: {runs}", file=sys.stderr)
        return 1
    print(json.dumps({
        "nodes": a.nodes,
        "duration_s": a.duration,
        "period_s": p,
        "payload_bytes": a.payload_bytes,
        "bitrate_bps": a.bitrate,
        "run_wall_s": run_s,
        "run_wall_s_all": [r[0] for r in runs],
        "import_and_compile_s": import_s,
        "sent": sent,
        "received": received,
        "ns3": NS3_VERSION,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
