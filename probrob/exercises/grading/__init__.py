"""Grading a class: ``probrob exercise grade``, ``new`` and ``gradescope-bundle``.

=====================  ==================================================================
module                 what it does
=====================  ==================================================================
``submissions``        a class's files from folders, a Canvas or a Moodle download
``grader``             the class: reference runs, workers (threads or Dask), ``--resume``
``sandbox``            one (student, exercise): scratch folder, child process, its outcome
``forkserver``         warm children forked from a server that imported pytest and numpy
``probe``              the pytest plugin of a graded run: points, log, memory limit
``guards``             the shortcuts: the reference kernel, the tests, other folders
``results``            outcomes, statuses, ``results.jsonl``, the digest of the tests
``outputs``            grades.csv, Canvas, Moodle, Gradescope results, feedback
``report``             report.md and report.png for the instructor
``gradescope``         the Gradescope autograder zip and what runs inside it
``scaffold``           ``probrob exercise new``
``cli``                the commands
=====================  ==================================================================

See ``docs/instructors.md`` ("For instructors").
"""
