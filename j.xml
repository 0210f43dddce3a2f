<?xml version='1.0' encoding='utf-8'?>
<testsuites name="/tmp/pytest-of-root/pytest-137/test_bad_input_is_one_sentence5/alice" time="0.000" tests="1" failures="0" errors="1">
  <testsuite name="submission" tests="1" failures="0" errors="1" skipped="0">
    <testcase classname="submission" name="graded">
      <error message="2 submissions: --gradescope and --junit take one; a batch writes its results to --out DIR">2 submissions: --gradescope and --junit take one; a batch writes its results to --out DIR</error>
    </testcase>
  </testsuite>
</testsuites>
