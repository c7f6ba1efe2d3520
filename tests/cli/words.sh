#!/usr/bin/env bash
# The project speaks of itself alone: no tracked text file (git ls-files; binary files skipped)
# names a work item, speaks in the first person singular or points outside the repository.
# Each hit is printed as FILE:LINE: TEXT, and the test fails if there is any.
# Catch2's class Catch::Session is code, not a word, and "helper function" (lambda, script, ...)
# is ordinary programming; both are allowed.
# usage: words.sh BIN_DIR WORK_DIR PYTHON   (BIN_DIR and PYTHON are not used; exit 77: no git)
root=$(cd "$(dirname "$0")/../.." && pwd)
source "$(dirname "$0")/common.sh"

if ! git -C "$root" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  echo "words: skipped ($root is not a git checkout)"
  exit 77
fi

# The patterns are put together from pieces, so that this file does not match them itself.
s="sess"; i="iss"; h="help"; m="m"; up=".."; dot="\\."
export WORDS_PATTERNS
WORDS_PATTERNS=$(printf '%s\n' \
  "\\b${s}ions?\\b" \
  "\\b${i}ue\\s*#?[0-9]+" \
  "\\b${h}ers?\\b(?!\\s+(functions?|lambdas?|scripts?|class(es)?|structs?|types?|methods?)\\b)" \
  "\\b${m}y\\b" \
  "${dot}${dot}/shared")

hits=$(cd "$root" && git ls-files -z | perl -0 -ne '
  BEGIN { @pat = map { qr/$_/i } grep { length } split /\n/, $ENV{WORDS_PATTERNS}; }
  chomp; $file = $_;
  next unless -f $file && !-l $file && -T $file;   # text files only
  open(FH, "<", $file) or next;
  local $/ = "\n";
  while (defined($line = <FH>)) {
    ($text = $line) =~ s/Catch::Session//g;
    for $p (@pat) {
      if ($text =~ $p) { chomp $line; print "$file:$.: $line\n"; last; }
    }
  }
  close FH;')

if [ -z "$hits" ]; then
  ok
else
  bad "$(printf '%s\n' "$hits" | wc -l) lines name a work item, speak as 'I' or point outside the tree:"
  printf '%s\n' "$hits"
fi

# The check itself: each pattern catches a line made of its pieces (built here, never written out).
probe=$(printf '%s\n' "a ${s}ion of work" "see ${i}ue 12" "a ${h}er did it" "${m}y notes" \
  "${up}/shared/spec" | perl -ne '
  BEGIN { @pat = map { qr/$_/i } grep { length } split /\n/, $ENV{WORDS_PATTERNS}; }
  for $p (@pat) { if ($_ =~ $p) { $n++; last; } } END { print $n + 0; }')
[ "$probe" = 5 ] && ok || bad "the patterns catch $probe of 5 probe lines"
allowed=$(printf '%s\n' "Catch::Session().run()" "a ${h}er function" "myfile, dummy, ${i}ues" \
  | perl -ne '
  BEGIN { @pat = map { qr/$_/i } grep { length } split /\n/, $ENV{WORDS_PATTERNS}; }
  s/Catch::Session//g; for $p (@pat) { if ($_ =~ $p) { $n++; last; } } END { print $n + 0; }')
[ "$allowed" = 0 ] && ok || bad "the patterns flag $allowed of 3 allowed lines"

summary words
