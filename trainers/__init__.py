"""Programs: run scenarios, collect data, train, evaluate, report; the ``uncertain-crowd`` CLI.

Folders by job (``common``, ``backends``, ``predictor``, ``sac``, ``evaluation``, ``study``,
``reproduce``) and what each may import: ARCHITECTURE.md at the repository's root.

Importing it checks that the ``policies`` package found is this project's: the top-level names
``policies`` and ``trainers`` are generic, and another installed distribution that provides one
would otherwise fail later with a confusing error.
"""

import policies as _policies

#: the distribution this package belongs to
DISTRIBUTION = "uncertain-crowd"

if getattr(_policies, "DISTRIBUTION", None) != DISTRIBUTION:
    raise ImportError(
        f"the `policies` package found at {getattr(_policies, '__file__', None)} is not "
        f"{DISTRIBUTION}'s: another distribution with a top-level `policies` package shadows "
        f"it. Uninstall that one (`pip show -f <name>` finds it) or use a fresh virtual "
        f"environment for {DISTRIBUTION}.")
