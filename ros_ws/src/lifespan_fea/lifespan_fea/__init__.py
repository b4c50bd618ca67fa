"""Tool library, plane-stress FEA, rainflow, Miner's rule and RUL; fea_node."""
