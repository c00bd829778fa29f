"""tiltmrac.runtime.core: the neutral core every other room of the runtime stands on (docs/runtime.md).

- ``logio``: the run log (``FlightLog``, its ``COLUMNS``) and run directories on disk;
- ``metrics``: the metrics of a run (metrics.json);
- ``laws``: the law registry (name, the tr_params law and alloc it flies, label, style);
- ``geometry``: the vehicle's rotor corners, spin signs and frame inertia;
- ``landing``: when a vehicle counts as landed (fly and sitl judge alike);
- ``realtime``: real-time scheduling of a control loop's thread;
- ``exit_codes``: the exit codes of the ``tiltmrac`` command;
- ``jsonio``: plain JSON of records, the table number format;
- ``schema``: the toolkit of the TOML files' validators (rules, errors, --set, did-you-mean).

The core imports no other room of the runtime; nothing in here imports sympy or casadi.
"""
