"""The FMI co-simulation master: units through FMI, systems, coupling, algorithms, the loop and observers; no physics."""
