"""`certroa recheck REGION [--case CASE] [--out F]`: re-run the proof a region file's record claims.

The proof is run again from its claim (`certroa.certificates.recheck`): the verifier with the recorded candidate,
level, domain, exclusion and settings, the SEP neighbourhood's Taylor bound, each child first.  The system is the
one the region records (as for `certroa check`); `--case` must be that system.  An exported and re-imported file
(kind reference with a record) counts as verified only once rechecked (`--out` writes it so).
Exit code 0 verified, 1 refuted, 3 inconclusive, 2 bad input.
"""

from __future__ import annotations

from pathlib import Path

from certroa.commands import add_command  # noqa: E402


def register(sub) -> None:
    p = add_command(
        sub, "recheck", "re-run the proof recorded in a region file: verified, refuted or inconclusive",
        "Re-run, from its recorded claim, the proof a region file carries (the verifier call with the recorded "
        "candidate, level, domain, exclusion and cell test, children first) on the case the region records (or "
        "--case).  A file that was exported and imported again, or any region of kind reference with a proof "
        "record, becomes verified only through this command.  Exit code 0 verified, 1 refuted, 3 inconclusive, "
        "2 bad input.",
        [("certroa recheck runs/case1/regions/lqr.npz", "re-prove a certificate of a finished run"),
         ("certroa recheck imported.npz --case mygrid.toml --out proven.npz",
          "re-prove an imported claim on your own case and keep the proven region")])
    p.add_argument("region", help="region file (DIR/regions/<method>.npz, `certroa verify --out`, Region.save)")
    p.add_argument("--case", default=None, help="the case the region was made for (default: the one it records)")
    p.add_argument("--out", default=None, help="write the rechecked region (.npz; kind verified when re-proven)")
    p.set_defaults(func=run)


def run(args) -> int:
    from certroa.certificates.recheck import recheck
    from certroa.commands.check import system_of
    from certroa.errors import ConfigError
    from certroa.regions import load_region

    region = load_region(args.region)
    if args.out and Path(args.out).is_dir():
        raise ConfigError(f"--out {args.out!r} is a directory; give a file name such as region.npz")
    system = system_of(region, args.case, Path(args.region))
    res = recheck(region, system)
    print(f"region {region.name!r} (kind {region.kind}), system {system.name!r}: {res.status} ({res.reason})")
    for kind, status, reason in res.steps:
        print(f"  {kind}: {status} - {reason}")
    if args.out:
        out = res.region if res.region is not None else region
        print(f"wrote {out.save(args.out, system=system)}")
    return res.exit_code
