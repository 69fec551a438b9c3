"""
LMI designs of the papers' controllers and their independent numerical certificates.

* :mod:`ft_formation.design.certificate`: generic re-check of LMI values by their
  eigenvalues (:func:`certify`) and a solver wrapper with fall-back (:func:`solve`);
* :mod:`ft_formation.design.delayed_consensus_hinf`: seed 000's Theorems 1-3 (Yu et al., Drones
  2024), gains ``K_a1, K_a2`` of Eq. (7).

"""
