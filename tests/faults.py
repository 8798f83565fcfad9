"""Faults injected into a lockstep run at a chosen tick (tests of the hardware backends)."""


def faults_before_write(exp, faults: dict) -> None:
    """``faults[k](transport)`` runs between tick k's read and its write: in lockstep the
    emulator is idle then (the read waited until it had served everything), so the fault
    takes effect at the same frame of every run."""
    tr = exp.transport
    write, count = tr.write, {"k": 0}

    def faulty(u):
        action = faults.get(count["k"])
        count["k"] += 1
        if action is not None:
            action(tr)
        write(u)
    tr.write = faulty
