package main

import (
	"bytes"
	"regexp"
)

// document is one YAML document of a manifest file.
type document struct {
	index     int    // 1-based
	firstLine int    // line of the file where its text starts
	text      []byte // without the separator line
}

var separator = regexp.MustCompile(`^---(\s.*)?$`)

// splitDocuments cuts a multi-document YAML file at its "---" lines,
// keeping each document's first line so that problems can point into the
// file. Documents that hold nothing but comments and blank lines are kept
// (the caller skips them as null), so the numbering matches the file.
func splitDocuments(content []byte) []document {
	var docs []document
	var current bytes.Buffer
	first := 1
	lines := bytes.SplitAfter(content, []byte("\n"))
	flush := func(next int) {
		if len(bytes.TrimSpace(current.Bytes())) > 0 {
			docs = append(docs, document{index: len(docs) + 1, firstLine: first, text: append([]byte(nil), current.Bytes()...)})
		}
		current.Reset()
		first = next
	}
	for i, line := range lines {
		if separator.Match(bytes.TrimRight(line, "\r\n")) {
			flush(i + 2)
			continue
		}
		current.Write(line)
	}
	flush(len(lines) + 1)
	return docs
}
