package main

import (
	"encoding/json"
	"fmt"
	"reflect"
	"sort"
	"strings"
)

// locateDecodeError finds the field of a fatal decoding error, which
// encoding/json reports without list indices (spec.ports.targetPort) or,
// for a type's own UnmarshalJSON (a malformed quantity), without any path.
// It walks the document beside the Go type it decodes into and returns the
// deepest field whose value alone fails to decode into its type, with the
// error of that value; ok is false when no single field fails.
func locateDecodeError(document []byte, into reflect.Type) (path string, err error, ok bool) {
	var tree any
	if json.Unmarshal(document, &tree) != nil {
		return "", nil, false
	}
	return locate(tree, into, "")
}

func locate(value any, t reflect.Type, path string) (string, error, bool) {
	for t.Kind() == reflect.Pointer {
		t = t.Elem()
	}
	raw, _ := json.Marshal(value)
	decodeErr := json.Unmarshal(raw, reflect.New(t).Interface())
	if decodeErr == nil {
		return "", nil, false
	}
	switch v := value.(type) {
	case map[string]any:
		keys := make([]string, 0, len(v))
		for key := range v {
			keys = append(keys, key)
		}
		sort.Strings(keys) // the first failing field in a stable order
		for _, key := range keys {
			child := v[key]
			if t.Kind() == reflect.Struct {
				if field, found := jsonField(t, key); found {
					if p, e, ok := locate(child, field.Type, join(path, key)); ok {
						return p, e, true
					}
				}
			} else if t.Kind() == reflect.Map {
				if p, e, ok := locate(child, t.Elem(), fmt.Sprintf("%s[%s]", path, key)); ok {
					return p, e, true
				}
			}
		}
	case []any:
		if t.Kind() == reflect.Slice || t.Kind() == reflect.Array {
			for i, child := range v {
				if p, e, ok := locate(child, t.Elem(), fmt.Sprintf("%s[%d]", path, i)); ok {
					return p, e, true
				}
			}
		}
	}
	if path == "" {
		return "", nil, false // the document as a whole: nothing narrower found
	}
	return path, decodeErr, true
}

// jsonField is the field of struct t that the JSON key names, looking
// through embedded ",inline" structs (TypeMeta, ProbeHandler).
func jsonField(t reflect.Type, key string) (reflect.StructField, bool) {
	for i := 0; i < t.NumField(); i++ {
		f := t.Field(i)
		name, _, _ := strings.Cut(f.Tag.Get("json"), ",")
		if name == key {
			return f, true
		}
		if name == "" && f.Anonymous {
			inner := f.Type
			for inner.Kind() == reflect.Pointer {
				inner = inner.Elem()
			}
			if inner.Kind() == reflect.Struct {
				if found, ok := jsonField(inner, key); ok {
					return found, true
				}
			}
		}
	}
	return reflect.StructField{}, false
}

func join(path, key string) string {
	if path == "" {
		return key
	}
	return path + "." + key
}
