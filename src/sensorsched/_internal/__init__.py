"""Private modules of sensorsched: orchestration, storage, reports and the command line. Not an API;
import from :mod:`sensorsched` and its public modules instead."""
