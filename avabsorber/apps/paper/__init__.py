"""Reina and Delle Rose (2016), Section 4, reproduced.

- :mod:`.data`: the paper's stated parameters, xi grid and claims C1-C13 with
  their printed values, tolerances and thresholds, as data;
- :mod:`.readings`: a reading of the paper (one option at each open point);
- :mod:`.compute`: the computation of every claim's measures under a reading
  (the stated one by default);
- :mod:`.judge`: each claim's status and note;
- :mod:`.search`: the systematic search of the readings and the bound of C9
  (``avabsorber readings``); :mod:`.search_report` its table and reasons;
- :mod:`.reproduce`: the steps in order, gathered into a ``Reproduction``;
- :mod:`.report`: the claim-by-claim report (markdown and JSON).
"""

__all__: list = []
