import numpy as np
import pytest

from lava_proprio.data import stratified_split


def test_split_is_stratified_disjoint_and_seeded():
    labels = np.repeat(np.arange(10), 100)
    train, test = stratified_split(labels, 0.8, seed=3)
    assert len(train) == 800 and len(test) == 200
    assert sorted(train + test) == list(range(1000))
    assert np.bincount(labels[train]).tolist() == [80] * 10
    assert np.bincount(labels[test]).tolist() == [20] * 10
    assert stratified_split(labels, 0.8, seed=3) == (train, test)
    other = stratified_split(labels, 0.8, seed=4)
    assert other[0] != train
    assert all(isinstance(i, int) for i in train)


def test_split_small_and_uneven_classes():
    labels = np.array([0, 0, 0, 1, 1, 2])  # class 2 has a single trial
    train, test = stratified_split(labels, 0.8, seed=0)
    assert sorted(train + test) == list(range(6))
    assert set(labels[test]) == {0, 1}      # every class with >= 2 trials is tested
    assert 5 in train
    with pytest.raises(ValueError, match="train_fraction"):
        stratified_split(labels, 1.0)
