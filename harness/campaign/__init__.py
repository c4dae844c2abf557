"""Campaigns: many perturbed runs of one scenario, one table (``uavform campaign``, docs/campaigns.md).

``runner.run_campaign`` plans each distinct plan once and flies every run on a backend
(``backends``: local processes or Ray), writing ``runs.csv`` (``table``), ``summary.json`` and
the campaign's figures (``figures``).
"""
