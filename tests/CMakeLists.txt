# End-to-end tests of the `aerograsp` program (scripts that run the real binary).
