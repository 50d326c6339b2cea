"""The hand-written C source FMUs (``Tower``, ``PitchController``) and their build (``fmu.external.build``)."""
