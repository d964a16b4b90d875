"""The one PILOTING agent and what it is made of: settings, models, IIDM, the FDM strategies,
buffers, task spec, checkpoints and episode bookkeeping. Imports nothing else of taspl_core."""
