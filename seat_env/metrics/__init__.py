"""Performance metrics: tracking, chattering, actuator force, ISO 2631-1 ride comfort."""
