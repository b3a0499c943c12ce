"""The end-to-end demo: simulated vine -> perception -> cut plan -> validation."""
