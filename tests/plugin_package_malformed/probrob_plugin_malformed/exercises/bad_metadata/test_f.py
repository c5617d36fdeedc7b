def test_f(exercise_impl):
    assert exercise_impl(1) == 1
