"""Programs: run scenarios, collect data, train, evaluate, report; the ``uncertain-crowd`` CLI."""
